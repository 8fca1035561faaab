"""Fuzz the world loader: random YAML documents, mutated shipped worlds, mutated
text and random bytes.

Property: load_world returns a WorldSpec whose numbers are all finite, or raises WorldError
with one line of at most MAX_MESSAGE_CHARS characters (never anything else, whatever the
file); a shipped world still loads afterwards.
"""
import copy
import math
import os
import tempfile

from hypothesis import given
from hypothesis import strategies as st
import yaml

from sim_node import worldfile
from sim_node.worldfile import list_worlds, load_world, WorldError, WorldSpec
from .fuzz_common import any_values, assert_finite, fuzz, hostile_floats

_TMP = tempfile.TemporaryDirectory(prefix='uhlm_fuzz_world_')
PATH = os.path.join(_TMP.name, 'fuzz.yaml')
SHIPPED = {name: open(os.path.join(worldfile.WORLDS_DIR, name + '.yaml')).read()
           for name in list_worlds()}
TOKENS = ('&a ', '*a', '[', ']', '{', '}', ': ', '- ', '\n', '\n  ', '\t', '---\n', '...',
          '!!python/object:os.system ', '!!binary ', '!x ', '? ', '<<: ', '"', "'", '\\', '#',
          '\0', '\x85', '\ufeff', '1e308', '1.0e+400', '-.inf', '.nan', '9' * 300, 'null',
          'yes', '0x1f', '1:30', '2001-12-14', 'polygon', 'circle', 'box', 'points: ',
          'obstacles: ', 'radius: ', ' ' * 40)


def _load(data):
    if isinstance(data, str):
        data = data.encode('utf-8', errors='surrogatepass')
    with open(PATH, 'wb') as f:
        f.write(data)
    try:
        spec = load_world(PATH)
    except WorldError as exc:
        message = str(exc)
        assert '\n' not in message and len(message) <= worldfile.MAX_MESSAGE_CHARS, message
        assert message.startswith('fuzz.yaml: '), message
        return None
    assert isinstance(spec, WorldSpec)
    assert_finite([spec.size, spec.robot_radius, spec.start, spec.start_jitter, spec.goal,
                   spec.goal_radius], 'spec')
    for obstacle in spec.obstacles:
        assert_finite(obstacle, 'obstacle')
    assert len(spec.obstacles) <= worldfile.MAX_OBSTACLES
    return spec


def _still_works():
    assert load_world('one_obstacle').name == 'one_obstacle'


_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)    # libyaml: 10,001 obstacles fast


def _dump(data):
    try:
        return yaml.dump(data, Dumper=_DUMPER, allow_unicode=True)
    except (yaml.YAMLError, ValueError, TypeError, RecursionError):
        return None


schema_like = st.fixed_dictionaries({}, optional={
    'name': any_values(), 'size': any_values(), 'robot': any_values(), 'goal': any_values(),
    'obstacles': st.lists(st.dictionaries(st.sampled_from(
        ('type', 'center', 'radius', 'size', 'angle', 'points', 'motion')), any_values(),
        max_size=4), max_size=5)})


@fuzz
@given(data=st.one_of(any_values(), schema_like))
def test_random_yaml_documents(data):
    text = _dump(data)
    if text is not None:
        _load(text)
    _still_works()


def _leaves(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))


@fuzz
@given(world=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_mutated_shipped_worlds(world, data):
    doc = yaml.safe_load(SHIPPED[world])
    for _ in range(data.draw(st.integers(1, 3), label='mutations')):
        paths = list(_leaves(doc))
        path = data.draw(st.sampled_from(paths[1:]), label='path')
        parent = doc
        for step in path[:-1]:
            parent = parent[step]
        action = data.draw(st.sampled_from(('replace', 'number', 'delete', 'add', 'grow')),
                           label='action')
        if action == 'replace':
            parent[path[-1]] = data.draw(any_values(), label='value')
        elif action == 'number':
            parent[path[-1]] = data.draw(hostile_floats(), label='number')
        elif action == 'delete':
            del parent[path[-1]]
        elif action == 'add' and isinstance(parent, dict):
            parent[data.draw(st.text(max_size=8), label='key')] = data.draw(any_values())
        elif action == 'grow':                 # many copies of an element (obstacles, points)
            # (10,001 obstacles and 20,001 entries are fixed cases in test_sim_worldfile.py)
            n = data.draw(st.sampled_from((2, 3, 65, 1000)), label='copies')
            value = parent[path[-1]]
            parent[path[-1]] = [copy.deepcopy(value) for _ in range(n)] \
                if not isinstance(value, list) or not value else \
                [copy.deepcopy(value[0]) for _ in range(n)]
    text = _dump(doc)
    if text is not None:
        _load(text)
    _still_works()


@fuzz
@given(world=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_mutated_world_text(world, data):
    text = SHIPPED[world]
    for _ in range(data.draw(st.integers(1, 4), label='edits')):
        at = data.draw(st.integers(0, len(text)), label='at')
        cut = data.draw(st.integers(0, 20), label='cut')
        token = data.draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=6)), label='token')
        repeat = data.draw(st.sampled_from((1, 1, 2, 50, 5000)), label='repeat')
        text = text[:at] + token * repeat + text[at + cut:]
    _load(text)
    _still_works()


@fuzz
@given(blob=st.one_of(st.binary(max_size=200),
                      st.sampled_from((b'\xff\xfe', b'\xef\xbb\xbfsize: [1.0, 1.0]',
                                       b'\x00' * 100, b'size: [\xe9]'))))
def test_random_bytes(blob):
    _load(blob)
    _still_works()


def test_fixed_documents_load_or_are_refused():
    """A shipped world loads through the fuzz helper and a NaN size is refused by it."""
    assert _load(SHIPPED['u_trap']) is not None
    assert _load(SHIPPED['u_trap'].replace('size: [20.0, 20.0]', 'size: [.nan, 20.0]')) is None
    assert math.isfinite(load_world('cluttered').size[0])
