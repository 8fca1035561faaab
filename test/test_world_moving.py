"""Moving obstacles (an obstacle's motion): their paths, what the beams and the robot see of
them, the blocking rule, resets, refusals, the shipped world traffic (no rclpy)."""
import copy
import math
import os

import numpy as np
import pytest
from test_world_doors import wavy_trace
import yaml

from sim_node import geometry
from sim_node.world import load_world, parse_world, World, WorldError

HERE = os.path.dirname(__file__)
HELD_OUT = os.path.join(HERE, 'worlds', 'traffic_held_out.yaml')
AHEAD = 6           # of 12 beams: straight ahead
# A 12 x 8 room; the robot stands at (1.5, 4) facing +x, the goal far in the corner.
ROOM = {
    'name': 'street',
    'size': [12.0, 8.0],
    'robot': {'radius': 0.2, 'start': [1.5, 4.0, 0.0]},
    'goal': {'position': [11.0, 7.0], 'radius': 0.5},
}
# A disc crossing the robot's line of sight at x = 4: y 1 .. 7 at 0.5 m/s (6 s each way).
CROSSING = {'type': 'circle', 'center': [4.0, 1.0], 'radius': 0.4,
            'motion': {'waypoints': [[4.0, 7.0]], 'speed': 0.5}}


def street(*obstacles, **robot):
    data = copy.deepcopy(ROOM)
    data['obstacles'] = [copy.deepcopy(o) for o in obstacles]
    data['robot'].update(robot)
    return parse_world(data, source='street.yaml')


def expect_error(fragments, *obstacles, **robot):
    with pytest.raises(WorldError) as info:
        street(*obstacles, **robot)
    message = str(info.value)
    assert message.startswith('street.yaml: ') and '\n' not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def positions_at(world, times):
    """{t: moving_positions()} at sim times t (s since the episode start) standing still."""
    out = {}
    for t in sorted(times):
        while world.episode_time < t - 1e-9:
            world.step(0.0, 0.0)
        out[t] = world.moving_positions()[0]
    return out


# ------------------------------------------------------------------ paths
@pytest.mark.parametrize('loop,expected', [
    # out along three sides of the square and back the way it came (12 m: 24 s to and fro)
    (False, {0.0: (2.0, 2.0), 4.0: (6.0, 2.0), 6.0: (6.0, 4.0), 12.0: (2.0, 6.0),
             14.0: (4.0, 6.0), 20.0: (6.0, 2.0), 24.0: (2.0, 2.0), 26.0: (4.0, 2.0)}),
    # round the closed square (16 m): the fourth side leads back to the start
    (True, {0.0: (2.0, 2.0), 4.0: (6.0, 2.0), 6.0: (6.0, 4.0), 12.0: (2.0, 6.0),
            14.0: (2.0, 4.0), 16.0: (2.0, 2.0), 20.0: (6.0, 2.0), 32.0: (2.0, 2.0)}),
])
def test_a_box_follows_its_path_at_its_speed(loop, expected):
    square = {'type': 'box', 'center': [2.0, 2.0], 'size': [0.6, 0.4], 'angle': 0.2,
              'motion': {'waypoints': [[6.0, 2.0], [6.0, 6.0], [2.0, 6.0]], 'speed': 1.0,
                         'loop': loop}}
    world = World(street(square, start=[9.0, 1.5, 0.0]))
    world.reset()
    got = positions_at(world, expected)
    for t, (x, y) in expected.items():
        assert got[t] == pytest.approx((x, y), abs=1e-9), t


def test_back_and_forth_turns_at_the_last_waypoint():
    world = World(street(CROSSING))
    world.reset()
    times = (0.0, 4.0, 11.5, 12.0, 12.5, 14.0, 23.5, 24.0, 26.0)
    got = positions_at(world, times)
    ys = [round(got[t][1], 9) for t in times]
    assert ys == [1.0, 3.0, 6.75, 7.0, 6.75, 6.0, 1.25, 1.0, 2.0]
    assert all(got[t][0] == 4.0 for t in times)


def test_a_polygon_moves_its_centroid():
    tri = {'type': 'polygon', 'points': [[3.0, 1.0], [5.0, 1.0], [4.0, 2.5]],
           'motion': {'waypoints': [[4.0, 6.0]], 'speed': 1.0}}
    spec = street(tri)
    world = World(spec)
    world.reset()
    assert len(world.moving_positions()) == 1
    assert world.moving_positions()[0] == pytest.approx((4.0, 1.5))
    got = positions_at(world, (2.0,))
    assert got[2.0] == pytest.approx((4.0, 3.5), abs=1e-9)
    # the shape moved with it: its apex is now 1 m above the centroid
    assert world.clearance((4.0, 4.55)) == pytest.approx(0.05, abs=1e-6)


def test_speed_zero_is_a_static_obstacle():
    still = dict(CROSSING, motion={'waypoints': [[4.0, 7.0]], 'speed': 0.0})
    spec = street(still)
    world = World(spec)
    world.reset()
    assert world.moving_positions() == ()
    for _ in range(10):
        world.step(0.0, 0.0)
    assert world.clearance((4.0, 1.0)) == pytest.approx(-0.4)     # still where it was


# ------------------------------------------------------------------ sensing and collisions
def test_the_beam_ahead_sees_it_pass():
    world = World(street(CROSSING))
    world.reset()
    ranges = [float(world.scan()[AHEAD])]
    for _ in range(24):                         # 12 s: up past the line of sight y = 4
        world.step(0.0, 0.0)
        ranges.append(float(world.scan()[AHEAD]))
    assert ranges[0] == math.inf and ranges[-1] == math.inf
    # at t = 6 s its centre is on the line: the beam hits its near side at x = 3.6
    assert ranges[12] == pytest.approx(3.6 - 1.5)
    assert min(ranges) == pytest.approx(2.1)
    assert sum(r < math.inf for r in ranges) >= 3


def test_it_holds_against_a_robot_standing_still_and_that_is_a_collision():
    world = World(street(CROSSING, start=[4.0, 4.0, 0.0]))
    world.reset()
    results = [world.step(0.0, 0.0) for _ in range(16)]
    y = world.moving_positions()[0][1]
    # held just short of the disc: centres 0.6 m apart, within one substep (0.025 m)
    assert 4.0 - 0.6 - 0.025 - 1e-9 <= y < 4.0 - 0.6
    collided = [r.collided for r in results]
    assert not collided[0] and collided[-1]
    assert world.collisions == sum(collided) > 0
    first = results[collided.index(True)]
    assert first.contact == pytest.approx((4.0, 3.8), abs=1e-3)
    assert world.last_contact == pytest.approx((4.0, 3.8), abs=1e-3)
    assert world.pose[:2] == (4.0, 4.0)         # never pushed
    for _ in range(3):                          # the robot leaves: the obstacle moves on
        result = world.step(1.0, 0.0)
    assert not result.collided and world.moving_positions()[0][1] > 4.0 - 0.6
    ended = World(street(CROSSING, start=[4.0, 4.0, 0.0]), stop_on_collision=True)
    ended.reset()
    while True:
        result = ended.step(0.0, 0.0)
        if result.done:
            break
    assert result.outcome == 'collision' and result.steps == collided.index(True) + 1


def test_the_robot_never_overlaps_a_moving_obstacle():
    world = World('traffic', seed=3)
    rng = np.random.default_rng(0)
    contacts = 0
    for _ in range(4):
        world.reset()
        for _ in range(120):
            result = world.step(float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-3.0, 3.0)))
            assert world.clearance(world.pose[:2]) > world.spec.robot_radius
            contacts += result.collided
            if result.done:
                break
    assert contacts > 0


def test_a_goal_may_lie_on_the_way_of_a_moving_obstacle():
    over = dict(CROSSING, center=[11.0, 5.0], motion={'waypoints': [[11.0, 7.5]], 'speed': 0.5})
    spec = street(over)                                 # not refused
    world = World(spec)
    world.set_goal(11.0, 5.0)                           # under it now: accepted
    assert world.goal == (11.0, 5.0)


# ------------------------------------------------------------------ episodes
def test_reset_and_restart_put_it_back_before_the_start_is_drawn():
    # A disc reaching into the jitter box (y up to 5), moving away from it, up to y = 7.5.
    away = {'type': 'circle', 'center': [4.0, 5.2], 'radius': 0.4,
            'motion': {'waypoints': [[4.0, 7.5]], 'speed': 1.0}}
    spec = street(away, start=[4.0, 4.0, 0.0], start_jitter=[1.0, 1.0, 0.0])
    world = World(spec, seed=2)
    for episode in range(30):
        x, y, _ = world.reset()
        assert world.moving_positions() == ((4.0, 5.2),)
        assert geometry.distance_to_obstacle((x, y), spec.obstacles[0]) > 0.2, (episode, x, y)
        for _ in range(4):
            world.step(0.0, 0.0)
        assert world.moving_positions()[0][1] == pytest.approx(7.2)
    world.restart()
    assert world.moving_positions() == ((4.0, 5.2),)
    world.reset()
    assert world.moving_positions() == ((4.0, 5.2),)


def _drive(world):
    return wavy_trace(world, 3, 80, 0.8, 0.5, 0.2, lambda r: r.pose + (r.collided, r.contact)
                      + world.moving_positions())


def test_same_seed_and_commands_give_identical_runs():
    assert _drive(World('traffic', seed=4)) == _drive(World('traffic', seed=4))
    assert _drive(World(HELD_OUT, seed=4)) == _drive(World(HELD_OUT, seed=4))


# ------------------------------------------------------------------ refusals
def test_motion_refusals_are_one_line_naming_the_field():
    def moving(**motion):
        return dict(CROSSING, motion=dict(CROSSING['motion'], **motion))

    cases = [
        (moving(waypoints=[[4.0, 7.0, 1.0]]), 'obstacles[0].motion.waypoints[0]: must have 2'),
        (moving(waypoints=[['a', 7.0]]), 'obstacles[0].motion.waypoints[0][0]: must be a '
                                         'number'),
        (moving(waypoints=[]), 'obstacles[0].motion.waypoints: must be a non-empty list'),
        (moving(waypoints=[4.0, 7.0]), 'obstacles[0].motion.waypoints[0]: must be a list'),
        (moving(waypoints=[[4.0, 7.0]] * 65), 'obstacles[0].motion.waypoints: at most 64'),
        (moving(waypoints=[[4.0, 9.0]]), 'obstacles[0].motion.waypoints[0]: (4, 9) is outside '
                                         'the walls'),
        (moving(waypoints=[[4.0, 1.0]]), 'obstacles[0].motion.waypoints: the path has zero '
                                         'length'),
        (moving(speed=-0.5), 'obstacles[0].motion.speed: a negative speed'),
        (moving(speed='fast'), 'obstacles[0].motion.speed: must be a number'),
        (moving(speed=math.inf), 'obstacles[0].motion.speed: must be finite'),
        (moving(loop=1), 'obstacles[0].motion.loop: must be true or false'),
        (moving(loop='yes please'), 'obstacles[0].motion.loop: must be true or false'),
        (moving(wobble=1), 'obstacles[0].motion.wobble: unknown key'),
        (dict(CROSSING, motion={'speed': 1.0}), 'obstacles[0].motion.waypoints: missing'),
        (dict(CROSSING, motion=[[4.0, 7.0]]), 'obstacles[0].motion: must be a mapping'),
        (dict(CROSSING, center=[-0.5, 1.0]), 'obstacles[0].motion: the path starts at '
                                             '(-0.5, 1)'),
        (dict(CROSSING, center=[1.5, 3.5]), 'robot.start: robot disc at (1.5, 4) overlaps'),
    ]
    for obstacle, fragment in cases:
        expect_error((fragment,), obstacle)
    # a still one must not hold the goal; a moving one may
    still = dict(CROSSING, center=[11.0, 7.0], motion={'waypoints': [[11.0, 1.0]], 'speed': 0})
    expect_error(('goal.position: (11, 7) is inside obstacles[0]',), still)


def test_a_file_with_motion_loads_through_the_hardened_loader(tmp_path):
    data = dict(copy.deepcopy(ROOM), obstacles=[CROSSING])
    path = tmp_path / 'street.yaml'
    path.write_text(yaml.safe_dump(data))
    spec = load_world(str(path))
    motion = spec.obstacles[0].motion
    assert motion.waypoints == ((4.0, 7.0),) and motion.speed == 0.5 and motion.loop is False


# ------------------------------------------------------------------ ground truth, worlds
def test_grid_helpers_leave_moving_obstacles_out():
    wall = {'type': 'box', 'center': [6.0, 4.0], 'size': [0.4, 8.0],
            'motion': {'waypoints': [[6.5, 4.0]], 'speed': 0.1}}
    assert geometry.goal_reachable(street(wall))
    still = dict(wall, motion=dict(wall['motion'], speed=0.0))
    assert not geometry.goal_reachable(street(still))


def test_traffic_runs_headless_and_plots(tmp_path):
    from sim_node.plotting import plot_trajectories
    from uhlm_ros.experiments.headless import run_headless, RunConfig
    spec = load_world('traffic')
    assert [o.motion.speed for o in spec.obstacles] == [0.4, 0.6]
    assert geometry.goal_reachable(spec)
    rec, _ = run_headless(RunConfig(world='traffic', episodes=1))
    assert len(rec.episodes) == 1 and rec.episodes[0].outcome in ('goal', 'timeout')
    out = plot_trajectories(spec, [[(1.5, 4.0), (5.0, 4.0)]], str(tmp_path / 't.png'))
    with open(out, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'


def test_the_moving_worlds_stay_out_of_tuning():
    from uhlm_ros.experiments.tune import score, tuning_worlds
    assert 'traffic' not in tuning_worlds()
    spec = load_world(HELD_OUT)
    assert sum(o.motion is not None for o in spec.obstacles) == 3
    assert geometry.goal_reachable(spec)
    with pytest.raises(ValueError, match='held-out'):
        score('rules', {}, (HELD_OUT,), seeds=(100,), episodes=1)
