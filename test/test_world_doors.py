"""World files with their own episode_timeout, and doors (closed until an episode, toggled at
run time): loading, refusals, the World's schedule, overrides and determinism (no rclpy)."""
import copy
import math

import pytest
import yaml

from sim_node import geometry
from sim_node.world import (DEFAULT_EPISODE_TIMEOUT, effective_episode_timeout, load_world,
                            World, WorldError)

# A 12 x 8 room split by a wall at x = 6 with a door at y 3.4..4.6 and a gap at the top.
ROOM = {
    'name': 'room',
    'size': [12.0, 8.0],
    'robot': {'radius': 0.2, 'start': [2.0, 4.0, 0.0]},
    'goal': {'position': [10.0, 4.0], 'radius': 0.5},
    'obstacles': [
        {'type': 'box', 'center': [6.0, 1.7], 'size': [0.3, 3.4]},
        {'type': 'box', 'center': [6.0, 5.5], 'size': [0.3, 1.8]},
    ],
}
DOOR = {'name': 'door1', 'center': [6.0, 4.0], 'size': [0.3, 1.2]}


class _Dumper(yaml.SafeDumper):
    """Writes shared lists out again (world files refuse YAML aliases)."""

    def ignore_aliases(self, data):
        return True


def write(tmp_path, data, name='room.yaml'):
    path = tmp_path / name
    path.write_text(yaml.dump(data, Dumper=_Dumper))
    return str(path)


def room(tmp_path, **top):
    data = copy.deepcopy(ROOM)
    data.update(top)
    return load_world(write(tmp_path, data))


def expect_error(tmp_path, fragments, **top):
    data = copy.deepcopy(ROOM)
    data.update(top)
    with pytest.raises(WorldError) as info:
        load_world(write(tmp_path, data))
    message = str(info.value)
    assert message.startswith('room.yaml: ') and '\n' not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def run_to_end(world, linear=0.0, angular=0.0):
    while True:
        result = world.step(linear, angular)
        if result.done:
            return result


# ------------------------------------------------------------------ episode_timeout
def test_world_file_timeout_is_used_and_an_explicit_value_wins(tmp_path):
    spec = room(tmp_path, episode_timeout=5.0)
    assert spec.episode_timeout == 5.0
    world = World(spec)
    assert world.episode_timeout == 5.0 and world.max_steps == 10
    world.reset()
    result = run_to_end(world)
    assert result.outcome == 'timeout' and result.steps == 10
    for value in (None, 0, 0.0):               # the sim parameter's 0 is "unset" as well
        assert World(spec, episode_timeout=value).episode_timeout == 5.0
    explicit = World(spec, episode_timeout=2.0)
    assert explicit.episode_timeout == 2.0 and explicit.max_steps == 4
    explicit.reset()
    assert run_to_end(explicit).steps == 4
    assert effective_episode_timeout(spec, 7.5) == 7.5
    assert effective_episode_timeout(spec, 0.0) == 5.0


def test_without_a_world_timeout_the_default_is_120_s(tmp_path):
    spec = room(tmp_path)
    assert spec.episode_timeout is None
    assert World(spec).episode_timeout == DEFAULT_EPISODE_TIMEOUT == 120.0
    assert World(spec).max_steps == 240
    assert World(load_world('one_obstacle')).max_steps == 240   # shipped worlds: as before


def test_world_timeout_refusals(tmp_path):
    for bad, fragment in ((0.0, 'must be > 0'), (-1.0, 'must be > 0'), (2e6, 'must be <= 1e+06'),
                          ('long', 'must be a number'), (True, 'must be a number')):
        expect_error(tmp_path, ('episode_timeout: ', fragment), episode_timeout=bad)
    spec = room(tmp_path, episode_timeout=0.2)      # loads; shorter than one control period
    with pytest.raises(ValueError, match=r'episode_timeout \(0.2, from room.yaml\) must be >= '):
        World(spec)
    assert World(spec, control_period=0.1).max_steps == 2


# ------------------------------------------------------------------ doors
AHEAD = 6           # of 12 beams: straight ahead (+x from the start, toward the door)


def test_door_closed_before_its_episode_and_open_from_it(tmp_path):
    spec = room(tmp_path, doors=[dict(DOOR, closed_until_episode=2)])
    assert spec.doors[0].name == 'door1' and spec.doors[0].closed_until_episode == 2
    world = World(spec)
    seen = []
    for episode in range(4):
        world.reset()
        seen.append((world.doors['door1'], round(float(world.scan()[AHEAD]), 3)))
    # The beam ahead hits the door's face (x = 5.85) while closed, nothing within 6 m open.
    assert seen == [(False, 3.85), (False, 3.85), (True, math.inf), (True, math.inf)]


def test_driving_into_a_closed_door_collides_and_an_open_one_lets_through(tmp_path):
    spec = room(tmp_path, doors=[dict(DOOR, closed_until_episode=1)])
    world = World(spec)
    world.reset()                                   # episode 0: closed
    result = run_to_end(world, linear=1.0)
    assert result.outcome == 'timeout' and world.collisions > 0
    assert world.pose[0] < 5.85 - 0.2 + 1e-3        # stopped at the door's face
    world.reset()                                   # episode 1: open, straight through
    result = run_to_end(world, linear=1.0)
    assert result.outcome == 'goal' and world.collisions == 0


def test_a_door_without_schedule_is_always_closed_and_a_default_name(tmp_path):
    spec = room(tmp_path, doors=[{'center': [6.0, 4.0], 'size': [0.3, 1.2]}])
    assert spec.doors[0].name == 'door0' and spec.doors[0].closed_until_episode is None
    world = World(spec)
    for _ in range(3):
        world.reset()
        assert world.doors == {'door0': False}
        assert not world.line_of_sight((5.0, 4.0), (7.0, 4.0))
    open_from_0 = World(room(tmp_path, doors=[dict(DOOR, closed_until_episode=0)]))
    assert open_from_0.doors == {'door1': True}      # before the first reset too
    assert open_from_0.line_of_sight((5.0, 4.0), (7.0, 4.0))


def test_set_door_acts_at_once_holds_over_resets_and_restart_returns_to_the_schedule(tmp_path):
    spec = room(tmp_path, doors=[dict(DOOR, closed_until_episode=2)])
    world = World(spec)
    world.reset()
    assert world.scan()[AHEAD] == pytest.approx(3.85)
    world.set_door('door1', True)                   # at once, mid-episode
    assert world.doors == {'door1': True} and world.scan()[AHEAD] == math.inf
    world.reset()                                   # episode 1: the schedule says closed
    assert world.doors == {'door1': True}
    world.set_door('door1', False)
    for _ in range(3):                              # episodes 2..4: the schedule says open
        world.reset()
        assert world.doors == {'door1': False}
        assert world.scan()[AHEAD] == pytest.approx(3.85)
    world.restart()                                 # the schedule from episode 0: closed
    assert world.doors == {'door1': False}
    world.set_door('door1', True)
    world.restart()
    assert world.doors == {'door1': False}
    world.reset()
    world.reset()
    world.reset()                                   # episode 2: open by the schedule
    assert world.episode == 2 and world.doors == {'door1': True}


def test_closing_a_door_on_the_robot_is_refused(tmp_path):
    spec = room(tmp_path, doors=[dict(DOOR, closed_until_episode=0)])
    world = World(spec)
    world.reset()
    for _ in range(8):                              # 4 m ahead: the centre at x = 6, in the door
        world.step(1.0, 0.0)
    assert world.pose[0] == pytest.approx(6.0)
    with pytest.raises(ValueError, match='door door1 not closed: the robot .* is in the doorway'):
        world.set_door('door1', False)
    assert world.doors == {'door1': True}           # nothing changed
    world.step(1.0, 0.0)                            # half a metre on: the disc is clear
    world.set_door('door1', False)
    assert world.doors == {'door1': False}
    with pytest.raises(ValueError, match="unknown door 'door9' \\(doors: door1\\)"):
        world.set_door('door9', True)
    with pytest.raises(ValueError, match='must be a bool'):
        world.set_door('door1', 1)


def test_a_goal_moved_into_a_door_is_refused(tmp_path):
    world = World(room(tmp_path, doors=[dict(DOOR, closed_until_episode=0)]))
    with pytest.raises(ValueError, match='inside door door1'):
        world.set_goal(6.0, 4.0)                    # the door is open, but may close


def test_jittered_starts_avoid_a_closed_door(tmp_path):
    data = copy.deepcopy(ROOM)
    data['robot'] = {'radius': 0.2, 'start': [4.0, 4.0, 0.0], 'start_jitter': [1.0, 1.0, 0.0]}
    # A door across the top of the jitter box: y 4.7 .. 5.1 (the box reaches y = 5).
    door = dict(DOOR, center=[4.0, 4.9], size=[2.0, 0.4], closed_until_episode=10)
    spec = load_world(write(tmp_path, dict(data, doors=[door])))
    world = World(spec, seed=3)
    inside = []
    for episode in range(40):
        x, y, _ = world.reset()
        in_door = geometry.distance_to_polygon((x, y), spec.doors[0].vertices()) < 0.2
        if episode < 10:
            assert world.clearance((x, y)) > 0.2, (episode, x, y)
        inside.append(in_door)
    assert not any(inside[:10]) and any(inside[10:])   # open, the doorway is a start like any
    world.set_door('door1', True)
    world.restart()                 # the schedule of episode 0 again: closed before the draws
    for episode in range(10):
        x, y, _ = world.reset()
        assert world.clearance((x, y)) > 0.2, (episode, x, y)


def test_door_refusals_are_one_line_naming_the_field(tmp_path):
    cases = [
        ([dict(DOOR, center=[11.9, 4.0])], ('doors[0]: a door outside the arena',)),
        ([dict(DOOR, center=[6.0, 0.2])], ('doors[0]: a door outside the arena',)),
        ([DOOR, dict(DOOR, center=[6.0, 7.0])], ("doors[1].name: duplicate door name 'door1'",
                                                 'doors[0]')),
        ([dict(DOOR, name='')], ('doors[0].name: must be a non-empty string',)),
        ([dict(DOOR, name=3)], ('doors[0].name: must be a non-empty string',)),
        ([dict(DOOR, name='a/b')], ('doors[0].name: must be letters, digits and _',)),
        ([dict(DOOR, closed_until_episode=-1)], ('doors[0].closed_until_episode: must be an '
                                                 'integer',)),
        ([dict(DOOR, closed_until_episode=2.0)], ('doors[0].closed_until_episode: ',)),
        ([dict(DOOR, closed_until_episode=True)], ('doors[0].closed_until_episode: ',)),
        ([dict(DOOR, center=[2.2, 4.0])], ('robot.start: ', 'overlaps or touches doors[0] '
                                           '(door1)')),
        ([dict(DOOR, center=[10.0, 4.0])], ('goal.position: ', 'inside doors[0] (door1)')),
        ([dict(DOOR, size=[0.0, 1.2])], ('doors[0].size[0]: must be > 0',)),
        ([dict(DOOR, hinge=1)], ('doors[0].hinge: unknown key',)),
        ([{'name': 'x', 'size': [1.0, 1.0]}], ('doors[0].center: missing required key',)),
        ({'center': [6.0, 4.0]}, ('doors: must be a list',)),
    ]
    for doors, fragments in cases:
        expect_error(tmp_path, fragments, doors=doors)


# ------------------------------------------------------------------ doorway.yaml, determinism
def test_shipped_doorway_opens_at_episode_5():
    spec = load_world('doorway')
    assert [(d.name, d.closed_until_episode) for d in spec.doors] == [('door1', 5)]
    world = World(spec, seed=0)
    states = []
    for _ in range(7):
        world.reset()
        states.append(world.doors['door1'])
        # the straight line start -> goal crosses the doorway
        assert world.line_of_sight((5.0, 4.0), (7.0, 4.0)) == states[-1]
        assert world.line_of_sight((5.0, 7.2), (7.0, 7.2))      # the long way is always open
    assert states == [False] * 5 + [True] * 2


def wavy_trace(world, episodes, steps, linear, swing, rate, record, begin=None):
    """``episodes`` episodes of at most ``steps`` steps of (linear, swing * sin(rate * k +
    episode)): ``record(result)`` of each step and each episode's last scan (``begin(episode)``
    runs after each reset), the trace two worlds of one seed share."""
    trace = []
    for episode in range(episodes):
        world.reset()
        if begin is not None:
            begin(episode)
        for k in range(steps):
            result = world.step(linear, swing * math.sin(rate * k + episode))
            trace.append(record(result))
            if result.done:
                break
        trace.append(tuple(world.scan()))
    return trace


def _drive(world):
    def open_door1_in_episode_1(episode):
        if episode == 1:
            world.set_door('door1', True)
    return wavy_trace(world, 7, 30, 1.0, 0.4, 0.3, lambda r: r.pose + (r.collided,),
                      open_door1_in_episode_1)


def test_same_seed_and_calls_give_identical_runs():
    assert _drive(World('doorway', seed=5)) == _drive(World('doorway', seed=5))


def test_doorway_plots(tmp_path):
    from sim_node.plotting import plot_trajectories
    out = plot_trajectories('doorway', [[(2.0, 4.0), (4.0, 6.0)]], str(tmp_path / 'd.png'))
    with open(out, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
