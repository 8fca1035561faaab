"""World files: one test per kind of error, the shipped worlds load and are solvable, plotting."""
import copy
import math

import numpy as np
import pytest
import yaml

from sim_node import geometry
from sim_node.plotting import plot_trajectories
from sim_node.world import Box, Circle, list_worlds, load_world, Polygon, World, WorldError

VALID = {
    'name': 'case',
    'size': [20.0, 20.0],
    'robot': {'radius': 0.2, 'start': [2.0, 2.0, 0.0], 'start_jitter': [1.0, 1.0, 3.1416]},
    'goal': {'position': [18.0, 18.0], 'radius': 0.5},
    'obstacles': [
        {'type': 'circle', 'center': [10.0, 10.0], 'radius': 2.5},
        {'type': 'box', 'center': [5.0, 14.0], 'size': [1.0, 3.0], 'angle': 0.3},
        {'type': 'polygon', 'points': [[12, 3], [15, 3], [13.5, 6]]},
    ],
}


def write(tmp_path, data, name='case.yaml'):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return str(path)


def mutated(edit):
    data = copy.deepcopy(VALID)
    edit(data)
    return data


def expect_error(tmp_path, data, *fragments):
    with pytest.raises(WorldError) as info:
        load_world(write(tmp_path, data))
    message = str(info.value)
    assert message.startswith('case.yaml: '), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_valid_file_loads(tmp_path):
    spec = load_world(write(tmp_path, VALID))
    assert spec.name == 'case' and spec.size == (20.0, 20.0) and spec.robot_radius == 0.2
    assert spec.start == (2.0, 2.0, 0.0) and spec.goal == (18.0, 18.0)
    assert [type(o) for o in spec.obstacles] == [Circle, Box, Polygon]
    assert spec.source.endswith('case.yaml')
    with pytest.raises(Exception):
        spec.name = 'other'                        # frozen


def test_error_message_format(tmp_path):
    def edit(d):
        d['obstacles'][0]['radius'] = -1.0
    expect_error(tmp_path, mutated(edit), 'case.yaml: obstacles[0].radius: must be > 0')


def test_error_unreadable_file(tmp_path):
    with pytest.raises(WorldError, match='cannot read'):
        load_world(str(tmp_path / 'missing.yaml'))
    (tmp_path / 'dir.yaml').mkdir()
    with pytest.raises(WorldError, match='dir.yaml'):
        load_world(str(tmp_path / 'dir.yaml'))


def test_error_unknown_shipped_name():
    with pytest.raises(WorldError, match='no such shipped world.*one_obstacle'):
        load_world('no_such_world')


def test_error_invalid_yaml(tmp_path):
    expect_error(tmp_path, 'size: [20, 20\nrobot: {', 'invalid YAML')


def test_error_unsafe_yaml_tag(tmp_path):
    expect_error(tmp_path, 'size: !!python/object/apply:os.system ["true"]\n', 'invalid YAML')


def test_error_duplicate_key(tmp_path):
    text = yaml.safe_dump(VALID) + 'size: [10.0, 10.0]\n'
    expect_error(tmp_path, text, 'duplicate key')


def test_error_empty_or_not_a_mapping(tmp_path):
    expect_error(tmp_path, '', 'empty world file')
    expect_error(tmp_path, '- 1\n- 2\n', 'must be a mapping')


def test_error_unknown_key(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d.update(gravity=9.8)), 'gravity: unknown key')
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(speed=1.0)),
                 'robot.speed: unknown key')
    expect_error(tmp_path, mutated(lambda d: d['obstacles'][1].update(colour='red')),
                 'obstacles[1].colour: unknown key')


def test_error_missing_key(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d.pop('goal')), 'goal: missing required key')
    expect_error(tmp_path, mutated(lambda d: d['robot'].pop('radius')),
                 'robot.radius: missing required key')


def test_error_wrong_type(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(radius='big')),
                 'robot.radius: must be a number, got str')
    expect_error(tmp_path, mutated(lambda d: d['goal'].update(radius=True)),
                 'goal.radius: must be a number, got bool')
    expect_error(tmp_path, mutated(lambda d: d.update(size=20)), 'size: must be a list')
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(start=[1.0, 2.0])),
                 'robot.start: must have 3 numbers')
    expect_error(tmp_path, mutated(lambda d: d.update(obstacles={'a': 1})),
                 'obstacles: must be a list')
    expect_error(tmp_path, mutated(lambda d: d.update(name=3)), 'name: must be a non-empty')


def test_error_yaml11_exponent_hint(tmp_path):
    expect_error(tmp_path, yaml.safe_dump(VALID).replace('radius: 0.2', 'radius: 2e-1'),
                 'robot.radius', 'write 1.0e-3')


def test_error_non_finite(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['goal'].update(position=[math.nan, 3.0])),
                 'goal.position[0]: must be finite')


def test_error_unknown_obstacle_type(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['obstacles'].append({'type': 'cone'})),
                 'obstacles[3].type: must be circle, box or polygon')


def test_error_bad_polygon(tmp_path):
    concave = [[0, 0], [4, 0], [2, 1], [4, 4], [0, 4]]
    expect_error(tmp_path, mutated(
        lambda d: d['obstacles'].append({'type': 'polygon', 'points': concave})),
        'obstacles[3].points: polygon must be convex')
    expect_error(tmp_path, mutated(
        lambda d: d['obstacles'].append({'type': 'polygon', 'points': [[0, 0], [1, 1], [2, 2]]})),
        'obstacles[3].points: polygon has zero area')


def test_error_absurd_sizes(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d.update(size=[1e6, 20.0])), 'size[0]: must be <=')
    expect_error(tmp_path, mutated(lambda d: d.update(size=[0.1, 20.0])), 'size[0]: must be >=')
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(radius=8.0)), 'robot.radius')
    expect_error(tmp_path, mutated(lambda d: d['obstacles'][0].update(center=[1e5, 1.0])),
                 'obstacles[0].center[0]', 'absurdly far')
    # distinct dicts: safe_dump writes one object listed twice as an anchor and aliases
    many = [{'type': 'circle', 'center': [19.0, 1.0], 'radius': 0.1} for _ in range(10001)]
    expect_error(tmp_path, mutated(lambda d: d.update(obstacles=many)), 'at most 10000')


def test_error_start_inside_obstacle(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(start=[10.0, 12.6, 0.0])),
                 'robot.start', 'overlaps or touches obstacles[0]')


def test_error_start_outside_walls(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(start=[0.1, 5.0, 0.0])),
                 'robot.start', 'outside the walls')
    expect_error(tmp_path, mutated(lambda d: d['robot'].update(start_jitter=[3.0, 0.0, 0.0])),
                 'robot.start_jitter', 'outside the walls')


def test_error_goal_inside_obstacle(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['goal'].update(position=[13.5, 4.0])),
                 'goal.position', 'inside obstacles[2]')


def test_error_goal_outside_walls(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['goal'].update(position=[21.0, 4.0])),
                 'goal.position', 'outside the walls')


def test_error_start_in_goal(tmp_path):
    expect_error(tmp_path, mutated(lambda d: d['goal'].update(position=[2.3, 2.0])),
                 'robot.start', 'inside the goal radius')


# ------------------------------------------------------------------ shipped worlds
REQUIRED = ('one_obstacle', 'multi_obstacle', 'u_trap', 'corridor', 'cluttered')


def test_shipped_worlds_listed():
    assert set(REQUIRED) <= set(list_worlds())


@pytest.mark.parametrize('name', REQUIRED)
def test_shipped_world_loads_and_goal_is_reachable(name):
    spec = load_world(name)
    assert spec.name == name
    assert geometry.goal_reachable(spec, resolution=0.05), name
    world = World(spec, seed=0)
    for _ in range(10):                        # jittered starts are free and inside the arena
        x, y, _yaw = world.reset()
        assert world.clearance((x, y)) > spec.robot_radius


def test_u_trap_goal_hidden_behind_the_base():
    spec = load_world('u_trap')
    world = World(spec)
    assert not world.line_of_sight(spec.start[:2], spec.goal)
    straight = math.dist(spec.start[:2], spec.goal)
    assert geometry.grid_path_length(spec) > straight + 3.0   # must go round an arm


def test_reachability_check_detects_a_blocked_goal(tmp_path):
    wall = {'type': 'box', 'center': [10.0, 10.0], 'size': [0.5, 20.0]}
    spec = load_world(write(tmp_path, mutated(lambda d: d.update(obstacles=[wall]))))
    assert not geometry.goal_reachable(spec)
    gap = {'type': 'box', 'center': [10.0, 9.0], 'size': [0.5, 18.0]}   # 2 m gap at the top
    spec = load_world(write(tmp_path, mutated(lambda d: d.update(obstacles=[gap]))))
    assert geometry.goal_reachable(spec)


# ------------------------------------------------------------------ plotting
def test_plot_trajectories_writes_png(tmp_path):
    spec = load_world('one_obstacle')
    world = World(spec, seed=1)
    trajectories = []
    for _ in range(2):
        world.reset()
        poses = [world.pose] + [world.step(1.0, 0.3).pose for _ in range(20)]
        trajectories.append(np.array(poses))
    trajectories.append(np.array(poses)[:, :2])
    out = plot_trajectories(spec, trajectories, str(tmp_path / 'run.png'),
                            markers=[(5.0, 5.0, 1), (7.0, 3.0, -1)], title='test')
    with open(out, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    with pytest.raises(ValueError):
        plot_trajectories(spec, [np.zeros((3, 4))], str(tmp_path / 'bad.png'))
