"""World files: one test per kind of error, the shipped worlds load and are solvable, plotting,
and hostile files each refused with one short line, fast and in little memory."""
import copy
import datetime
import math
import os
import random
import threading
import time
import tracemalloc

from fuzz.fuzz_common import billion_laughs, WORLD_HEAD as HEAD
import numpy as np
import pytest
import yaml

from sim_node import geometry, worldfile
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
REQUIRED = ('one_obstacle', 'multi_obstacle', 'u_trap', 'corridor', 'cluttered', 'double_u',
            'maze')


def test_shipped_worlds_listed():
    assert set(REQUIRED) <= set(list_worlds())


@pytest.mark.parametrize('name', sorted(list_worlds()))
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


# ------------------------------------------------------------------ hostile files
HOSTILE = {
    'laughs_name': (billion_laughs('name'), 'anchors (&a) are not allowed'),
    'laughs_type': (billion_laughs('type'), 'anchors (&a) are not allowed'),
    'alias_only': (HEAD + 'name: *undefined\n', 'alias'),
    'deep_flow': ('[' * 50000 + ']' * 50000, 'nest'),
    'deep_map': ('{a: ' * 50000 + '1' + '}' * 50000, 'nested deeper than'),
    'deep_block': ('- ' * 50000 + '1\n', 'nested deeper than'),
    'deep_keys': (''.join(' ' * i + 'k:\n' for i in range(1000)), 'nested deeper than'),
    'polygon_100k': (HEAD + 'obstacles:\n  - {type: polygon, points: [%s]}\n'
                     % ','.join('[%d,%d]' % (i % 9, i % 7) for i in range(100000)),
                     'a sequence of more than'),
    'polygon_65': (HEAD + 'obstacles:\n  - {type: polygon, points: [%s]}\n'
                   % ','.join('[%r,%r]' % (10 + math.cos(t), 10 + math.sin(t))
                              for t in np.linspace(0, 6.2, 65)),
                   'must have 3 to 64 points, got 65'),
    'many_nodes': (HEAD + 'obstacles: [%s]\n' % ','.join('[%s]' % ','.join('0' * 10000)
                                                         for _ in range(25)),
                   'more than 200000 nodes'),
    'huge_int': (HEAD.replace('20.0, 20.0', '9' * 200 + ', 20.0'), 'size[0]: must be <= 1000'),
    'huge_int_digits': (HEAD.replace('20.0, 20.0', '9' * 5000 + ', 20.0'), 'a scalar of 5000'),
    'huge_tagged_int': (HEAD.replace('[20.0, 20.0]', '[!!int 0x' + 'f' * 250 + ', 20.0]'),
                        'size[0]: must be <= 1000'),
    'long_name': (HEAD + 'name: ' + 'x' * 100000 + '\n', 'a scalar of 100000 characters'),
    'python_tag': (HEAD + 'name: !!python/object/apply:os.system ["true"]\n', 'not allowed'),
    'binary_tag': (HEAD + 'name: !!binary aGVsbG8=\n', 'not allowed'),
    'local_tag': (HEAD + 'name: !mine x\n', 'tag !mine is not allowed'),
    'two_documents': (HEAD + '---\n' + HEAD, 'more than one YAML document'),
    'collection_key': (HEAD + '? [1, 2]\n: 3\n', 'mapping keys must be scalars'),
    'nul_byte': (HEAD + 'name: "a\0b"\n', 'invalid YAML'),
    'too_large': (HEAD + '#' * (1 << 20), 'larger than the 1048576 bytes'),
    'name_list': (HEAD + 'name: [%s]\n' % ', '.join(['lol'] * 5000),
                  'name: must be a non-empty string, got list of 5000'),
}


def _hostile_path(tmp_path, case):
    path = tmp_path / ('%s.yaml' % case)
    path.write_text(HOSTILE[case][0], encoding='utf-8')
    return str(path)


@pytest.mark.parametrize('case', sorted(HOSTILE))
def test_hostile_file_refused_with_one_short_line(tmp_path, case):
    with pytest.raises(WorldError) as info:
        load_world(_hostile_path(tmp_path, case))
    message = str(info.value)
    assert message.startswith('%s.yaml: ' % case), message
    assert HOSTILE[case][1] in message, message
    assert '\n' not in message and len(message) <= worldfile.MAX_MESSAGE_CHARS, message


def test_hostile_files_refused_fast_and_small(tmp_path):
    """Every refusal within generous bounds (1 s and 50 MB is the target; the figures print)."""
    paths = [_hostile_path(tmp_path, case) for case in sorted(HOSTILE)] + ['/dev/zero']
    figures = []
    for path in paths:
        start = time.perf_counter()
        with pytest.raises(WorldError):
            load_world(path)
        seconds = time.perf_counter() - start
        tracemalloc.start()            # a second run for the memory (tracing slows it down)
        try:
            with pytest.raises(WorldError):
                load_world(path)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        figures.append((os.path.basename(path), seconds, peak / 1e6))
    print('\n'.join('%-24s %.3f s %6.2f MB (Python heap)' % f for f in figures))
    for name, seconds, megabytes in figures:
        assert seconds < 5.0, (name, seconds)
        assert megabytes < 50.0, (name, megabytes)


def test_int_beyond_float_range_is_not_finite():
    data = yaml.safe_load(HEAD)
    data['size'][0] = 10 ** 400                # only a Python caller can pass one (256 digits max)
    with pytest.raises(WorldError, match='size.0.: must be finite, got inf'):
        worldfile.parse_world(data)


def test_dev_zero_read_for_real():
    with pytest.raises(WorldError, match='zero: file is larger than the 1048576 bytes allowed'):
        load_world('/dev/zero')


def test_read_limit_does_not_trust_st_size(tmp_path):
    path = tmp_path / 'exact.yaml'
    path.write_bytes(b'#' * 100)
    assert worldfile.read_world_text(str(path), limit=100) == '#' * 100
    with pytest.raises(WorldError, match='larger than the 99 bytes'):
        worldfile.read_world_text(str(path), limit=99)


def test_fifo_without_writer_reads_empty(tmp_path):
    fifo = str(tmp_path / 'fifo.yaml')
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(WorldError, match='fifo.yaml: empty world file'):
        load_world(fifo)
    assert time.monotonic() - start < 1.0


def test_fifo_with_writer_loads(tmp_path):
    fifo = str(tmp_path / 'fifo.yaml')
    os.mkfifo(fifo)
    # O_RDWR on a FIFO (Linux) never blocks: this end is the writer; closing it is the EOF.
    writer = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)
    os.write(writer, yaml.safe_dump(VALID).encode())       # fits in the pipe buffer
    closer = threading.Timer(0.1, os.close, args=(writer,))
    closer.start()
    try:
        spec = load_world(fifo)              # waits for the EOF, not for st_size
    finally:
        closer.join()
    assert spec.name == 'case' and len(spec.obstacles) == 3


def test_fifo_with_silent_writer_times_out(tmp_path):
    fifo = str(tmp_path / 'fifo.yaml')
    os.mkfifo(fifo)
    writer = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)
    try:
        os.write(writer, b'size: [')         # and then nothing, and no EOF
        start = time.monotonic()
        with pytest.raises(WorldError, match='no end of file within 0.2 s'):
            worldfile.read_world_text(fifo, timeout=0.2)
        assert time.monotonic() - start < 1.0
    finally:
        os.close(writer)


def test_not_utf8_and_bad_path(tmp_path):
    path = tmp_path / 'latin.yaml'
    path.write_bytes(b'name: caf\xe9\n')
    with pytest.raises(WorldError, match='latin.yaml: cannot read world file: not UTF-8'):
        load_world(str(path))
    with pytest.raises(WorldError, match='cannot read'):
        load_world('bad\0name.yaml')
    with pytest.raises(WorldError, match='must be a name or a path, got int'):
        load_world(3)
    long_path = '/nonexistent/' + 'x' * 100000 + '.yaml'
    with pytest.raises(WorldError) as info:
        load_world(long_path)
    assert len(str(info.value)) <= worldfile.MAX_MESSAGE_CHARS


def test_yaml_layer_reads_numbers_like_pyyaml():
    """The composer's fast paths for plain numbers agree with yaml.safe_load (YAML 1.1)."""
    rng = random.Random(12)
    samples = ['0', '-0', '010', '1_000', '1.', '.5', '-.5', '1.0e5', '1.0e+5', '1e-3',
               '0x1F', '1:30', '.inf', '-.Inf', '.nan', '007', '2001-12-14', 'true', 'No',
               '~', 'null', '"1.0"', "'3'"]
    samples += [''.join(rng.choice('0123456789.-+eE_:x') for _ in range(rng.randint(1, 8)))
                for _ in range(3000)]
    for text in samples:
        try:
            expected = yaml.safe_load('a: %s' % text)
        except yaml.YAMLError:
            with pytest.raises(WorldError):
                worldfile.parse_yaml('a: %s' % text)
            continue
        got = worldfile.parse_yaml('a: %s' % text)
        if isinstance(expected['a'], (datetime.date, datetime.datetime)):
            assert got == {'a': text}, text          # timestamps stay strings here
        else:
            assert repr(got) == repr(expected), text


def test_timestamps_and_merge_keys_stay_plain_strings(tmp_path):
    parsed = worldfile.parse_yaml('a: 2001-12-14\n<<: {b: 1}\n')
    assert parsed == {'a': '2001-12-14', '<<': {'b': 1}}
    expect_error(tmp_path, yaml.safe_dump(VALID) + '<<: {x: 1}\n', '<<: unknown key')
