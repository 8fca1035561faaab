"""Several robots in one world (no rclpy): the `robots:` list and its refusals, robots that see
each other on the lidar and collide, shared episodes, and determinism."""
import copy
import math

import numpy as np
import pytest
import yaml

from sim_node.world import load_world, parse_world, World, WorldError

# Two robots on one line in a 12 x 6 room, facing each other, 4 m apart.
TWO = {
    'name': 'two',
    'size': [12.0, 6.0],
    'robots': [
        {'name': 'robot1', 'radius': 0.2, 'start': [4.0, 3.0, 0.0],
         'goal': {'position': [11.0, 3.0], 'radius': 0.3}},
        {'name': 'robot2', 'radius': 0.25, 'start': [8.0, 3.0, math.pi],
         'goal': {'position': [1.0, 3.0], 'radius': 0.3}},
    ],
}


def two(**changes):
    data = copy.deepcopy(TWO)
    for i, entry in changes.pop('robots', {}).items():
        data['robots'][i].update(entry)
    data.update(changes)
    return data


def refusal(data):
    with pytest.raises(WorldError) as err:
        parse_world(data, source='/x/two.yaml')
    message = str(err.value)
    assert '\n' not in message and message.startswith('two.yaml: ')
    return message


def steer(robot, speed=0.5):
    """A command that heads the robot for its goal."""
    x, y, yaw = robot.pose
    gx, gy = robot.goal
    error = math.remainder(math.atan2(gy - y, gx - x) - yaw, 2.0 * math.pi)
    return speed, max(-3.0, min(3.0, 4.0 * error))


def test_a_robots_list_loads_with_names_goals_and_one_robot_views():
    spec = parse_world(two())
    assert spec.robot_names == ('robot1', 'robot2')
    assert [r.goal for r in spec.robots] == [(11.0, 3.0), (1.0, 3.0)]
    # The one-robot fields are the first robot's; for_robot gives each robot's task alone.
    assert spec.start == (4.0, 3.0, 0.0) and spec.robot_radius == 0.2
    second = spec.for_robot(1)
    assert second.goal == (1.0, 3.0) and second.robot_radius == 0.25
    assert second.robot_names == ('robot2',) and second.obstacles == spec.obstacles


def test_a_one_robot_file_is_one_robot_without_a_name():
    spec = load_world('one_obstacle')
    assert spec.robot_names == ('',)
    assert spec.robots[0].goal == spec.goal and spec.robots[0].start == spec.start


@pytest.mark.parametrize('data, words', [
    (two(robots={1: {'name': 'robot1'}}), "robots[1].name: duplicate robot name 'robot1'"),
    (two(robots={0: {'name': 'robot 1'}}), 'robots[0].name: must be letters, digits and _'),
    (two(robots={1: {'start': [4.3, 3.1, 0.0]}}), 'robots[1].start: the start area of robot2'),
    (two(robots={1: {'start': [6.0, 3.0, 0.0], 'start_jitter': [1.7, 0.0, 0.0]}}),
     'robots[1].start: the start area of robot2'),
    (two(obstacles=[{'type': 'circle', 'center': [8.0, 3.0], 'radius': 0.5}]),
     'robots[1].start: robot disc at (8, 3) overlaps or touches obstacles[0]'),
    (two(robots={0: {'goal': {'position': [13.0, 3.0], 'radius': 0.3}}}),
     'robots[0].goal.position: (13, 3) is outside the walls'),
    (two(robots={0: {'colour': 'red'}}), 'robots[0].colour: unknown key'),
    (two(robots={1: {'goal': {'position': [8.1, 3.0], 'radius': 0.3}}}),
     'robots[1].start: start (8, 3) is already inside the goal radius'),
    (two(robot={'radius': 0.2, 'start': [1, 1, 0]}), 'robot: give either robots'),
    (dict(two(), robots=[]), 'robots: must be a non-empty list'),
    ({'size': [5, 5]}, 'robot: missing required key (or a robots list)'),
])
def test_a_bad_robots_list_gets_a_one_line_refusal(data, words):
    assert words in refusal(data)


def test_robots_see_each_other_on_the_lidar():
    world = World(parse_world(two()), n_beams=8)
    world.reset()
    robot1, robot2 = world.robots
    ahead = 4          # beam n/2 points straight ahead
    # Centres 4 m apart: each sees the other's disc surface 4 m less the other's radius.
    assert robot1.scan()[ahead] == pytest.approx(4.0 - 0.25, abs=1e-6)
    assert robot2.scan()[ahead] == pytest.approx(4.0 - 0.2, abs=1e-6)
    # Its own disc is never seen: behind robot1 is the wall 4 m away.
    assert robot1.scan()[0] == pytest.approx(4.0, abs=1e-6)
    # Without the other robot, the beam runs to the far wall (past range_max: no return).
    alone = World(parse_world(two()).for_robot(0), n_beams=8)
    alone.reset()
    assert math.isinf(alone.scan()[ahead])


def test_two_robots_driving_at_each_other_collide_and_both_count_it():
    world = World(parse_world(two()))
    world.reset()
    hits = []
    for _ in range(12):
        results = world.step_all([(1.0, 0.0), (1.0, 0.0)])
        hits.append([r.collided for r in results])
    robot1, robot2 = world.robots
    # They stop at contact, never overlapping (0.45 m between centres), at most one substep's
    # chord each (0.05 m) short of it: a move that would overlap is refused whole.
    gap = math.hypot(robot1.pose[0] - robot2.pose[0], robot1.pose[1] - robot2.pose[1])
    assert 0.45 <= gap <= 0.45 + 0.1 + 1e-6
    assert any(a and b for a, b in hits)
    assert robot1.collisions > 0 and robot2.collisions > 0
    assert robot1.last_contact is not None


def test_episodes_are_shared_and_a_robot_that_ends_stays_as_an_obstacle():
    spec = parse_world(two(robots={1: {'start': [8.0, 1.0, math.pi],
                                       'goal': {'position': [1.0, 1.0], 'radius': 0.3}}}))
    world = World(spec, episode_timeout=30.0)
    world.reset()
    robot1, robot2 = world.robots
    ended = None
    while not world.done:
        # robot2 waits until robot1 is home; robot1 heads home first.
        results = world.step_all([steer(robot1), (0.0, 0.0) if not robot1.done else steer(robot2)])
        if robot1.done and ended is None:
            ended = robot1.pose
            assert results[0] is not None and results[0].outcome == 'goal'
        elif ended is not None:
            assert results[0] is None               # ended: no more steps of its own
            assert robot1.pose == ended              # it stays where it stopped
            assert not world.done or robot2.done
    assert robot1.outcome == 'goal' and robot2.outcome == 'goal'
    assert robot2.steps > robot1.steps
    with pytest.raises(RuntimeError, match='call reset'):
        world.step_all([(0.0, 0.0), (0.0, 0.0)])
    world.reset()
    assert not robot1.done and robot1.steps == 0 and world.episode == 1


def test_a_multi_robot_world_refuses_step_and_a_wrong_command_count():
    world = World(parse_world(two()))
    world.reset()
    with pytest.raises(RuntimeError, match='step_all'):
        world.step(0.5, 0.0)
    with pytest.raises(ValueError, match='needs 2 commands'):
        world.step_all([(0.5, 0.0)])
    assert world.robot('robot2').index == 1
    with pytest.raises(ValueError, match="no robot 'robot9'"):
        world.robot('robot9')


def test_invalid_commands_are_per_robot():
    world = World(parse_world(two()))
    world.reset()
    results = world.step_all([(float('nan'), 0.0), (9.0, 0.0)])
    assert results[0].invalid_command and not results[0].clamped
    assert results[1].clamped and not results[1].invalid_command
    assert world.robots[0].pose[:2] == (4.0, 3.0)


def run_crossing(seed):
    world = World('crossing', seed=seed, noise_std=0.01)
    rows = []
    for _ in range(2):
        world.reset()
        while not world.done:
            world.step_all([steer(r) if not r.done else (0.0, 0.0) for r in world.robots])
        rows.append([(r.outcome, r.steps, r.collisions, r.pose, tuple(r.scan()))
                     for r in world.robots])
    return rows


def test_the_crossing_world_is_deterministic_and_every_robot_reaches_its_goal():
    first = run_crossing(3)
    assert first == run_crossing(3)
    assert first != run_crossing(4)
    assert all(outcome == 'goal' for episode in first for outcome, *_ in episode)


def test_starts_are_drawn_per_robot_and_the_first_robot_draws_as_alone():
    spec = yaml.safe_load(yaml.dump(two(robots={0: {'start_jitter': [0.5, 0.5, 1.0]},
                                                1: {'start_jitter': [0.5, 0.5, 1.0]}})))
    spec = parse_world(spec)
    world, alone = World(spec, seed=7), World(spec.for_robot(0), seed=7)
    poses = []
    for _ in range(3):
        world.reset()
        alone.reset()
        assert world.robots[0].pose == alone.pose
        poses.append(world.robots[1].pose)
    assert len(set(poses)) == 3 and all(np.isfinite(p).all() for p in poses)
