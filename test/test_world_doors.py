"""World files with their own episode_timeout, and doors (closed until an episode, toggled at
run time): loading, refusals, the World's schedule, overrides and determinism (no rclpy)."""
import copy

import pytest
import yaml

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


def write(tmp_path, data, name='room.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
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
