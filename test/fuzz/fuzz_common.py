"""Generators and checks shared by the fuzz modules (pure: no rclpy import here).

Generators: NaN, +-inf, 1e308 and other extremes, negative and huge values; arrays of length 0,
1, 12, 360 and 100,000 built by tiling a short drawn pattern (cheap even at 100,000); scan
metadata with ``angle_increment`` 0 or negative and ``range_min > range_max``; stamps and keys
going backwards, negative, far in the future.

Checks: ``assert_finite`` walks numbers, arrays, tuples, dicts, dataclasses and ROS messages
(any object with ``get_fields_and_field_types``), and flags the strings 'nan'/'inf' in records.
"""
import dataclasses
import math
import os

from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st
import numpy as np

HUGE = 1.7e308
SPECIAL_FLOATS = (0.0, -0.0, 1.0, -1.0, 0.5, math.pi, -math.pi, 2.0 * math.pi, math.nan,
                  math.inf, -math.inf, 1e308, -1e308, HUGE, -HUGE, 5e-324, -5e-324, 1e-300,
                  3.4e38, 3.5e38, 2.0 ** 31, -2.0 ** 31, 2.0 ** 63, 1e6, 1e9)
LENGTHS = (0, 1, 2, 11, 12, 13, 360, 100_000)


def fuzz(test):
    """Apply the long profile's seed (UHLM_FUZZ_SEED) to a Hypothesis test."""
    value = os.environ.get('UHLM_FUZZ_SEED')
    if value is not None and os.environ.get('UHLM_FUZZ_PROFILE') == 'long':
        test = hypothesis_seed(int(value))(test)
    return test


def hostile_floats():
    """Any float, weighted toward the values that break arithmetic."""
    return st.one_of(st.sampled_from(SPECIAL_FLOATS),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.floats(-50.0, 50.0))


def sane_floats(low=-50.0, high=50.0):
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def mixed_floats(low=-50.0, high=50.0):
    """Mostly sane values, sometimes hostile ones (so calls also reach the deep code)."""
    return st.one_of(sane_floats(low, high), sane_floats(low, high), hostile_floats())


@st.composite
def arrays(draw, values=None, lengths=LENGTHS):
    """A float array of a drawn length: a short drawn pattern tiled to that length."""
    n = draw(st.one_of(st.sampled_from(lengths), st.integers(0, 40)))
    pattern = draw(st.lists(values if values is not None else hostile_floats(),
                            min_size=1, max_size=8))
    out = np.resize(np.array(pattern, dtype=float), n)
    if draw(st.booleans()):                 # a LaserScan carries float32
        with np.errstate(over='ignore'):
            out = out.astype(np.float32)
    return out


def scan_ranges():
    return st.one_of(arrays(), arrays(values=sane_floats(0.0, 8.0), lengths=(12, 360)))


@st.composite
def scan_meta(draw):
    """(angle_min, angle_increment, range_min, range_max): valid, odd or hostile."""
    kind = draw(st.sampled_from(('valid', 'odd', 'hostile')))
    if kind == 'valid':
        return (-math.pi, math.pi / 6, 0.05, 6.0)
    if kind == 'odd':                       # 0 or negative increment, range_min > range_max
        return (draw(sane_floats(-10, 10)), draw(st.sampled_from((0.0, -math.pi / 6, -1e-9))),
                draw(sane_floats(0.0, 10.0)), draw(sane_floats(0.0, 10.0)))
    return tuple(draw(hostile_floats()) for _ in range(4))


def poses():
    return st.tuples(mixed_floats(), mixed_floats(), mixed_floats())


def goals():
    return st.tuples(mixed_floats(), mixed_floats())


def keys():
    """Observation keys (stamp nanoseconds): increasing, backwards, negative, far future."""
    return st.one_of(st.integers(0, 10 ** 12), st.integers(-2 ** 63, 2 ** 63),
                     st.sampled_from((0, -1, -10 ** 9, (2 ** 31 - 1) * 10 ** 9,
                                      (2 ** 31 - 1) * 10 ** 9 + 999_999_999, 2 ** 63 - 1)))


def any_values():
    """Values of any type a parameter or a YAML leaf could wrongly hold."""
    scalars = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70),
                        hostile_floats(), st.text(max_size=20), st.binary(max_size=8),
                        st.sampled_from(('', 'nan', 'inf', '1e-3', 'one_obstacle', 'True')))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
        max_leaves=8)


_BAD_STRINGS = ('nan', 'inf', '-inf', '+inf', 'infinity', '-infinity')


def assert_finite(value, where='value'):
    """Every number in ``value`` is finite; no record string reads 'nan' or 'inf'."""
    if value is None or isinstance(value, (bool, int)):
        return
    if isinstance(value, float):
        assert math.isfinite(value), '%s = %r' % (where, value)
    elif isinstance(value, str):
        for token in value.split():
            assert token.lower() not in _BAD_STRINGS, '%s = %r' % (where, value)
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in 'fc':
            assert np.all(np.isfinite(value)), '%s has non-finite entries' % where
    elif isinstance(value, np.generic):
        assert_finite(value.item(), where)
    elif isinstance(value, dict):
        for k, v in value.items():
            assert_finite(v, '%s[%r]' % (where, k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            assert_finite(v, '%s[%d]' % (where, i))
    elif dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            assert_finite(getattr(value, f.name), '%s.%s' % (where, f.name))
    elif hasattr(value, 'get_fields_and_field_types'):       # a ROS message
        for name in value.get_fields_and_field_types():
            assert_finite(getattr(value, name), '%s.%s' % (where, name))
    elif hasattr(value, '__len__') and hasattr(value, 'typecode'):  # array.array of a message
        assert_finite(list(value), where)


# ------------------------------------------------------------------ hostile world files
WORLD_HEAD = ('size: [20.0, 20.0]\nrobot: {radius: 0.2, start: [2.0, 2.0, 0.0]}\n'
              'goal: {position: [18.0, 18.0], radius: 0.5}\n')


def billion_laughs(where='name'):
    """The alias bomb (9 ** 9 'lol's once expanded) in ``name`` or in an obstacle ``type``."""
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(8):
        prev, cur = chr(ord('a') + i), chr(ord('b') + i)
        lines.append('%s: &%s [%s]' % (cur, cur, ', '.join(['*' + prev] * 9)))
    lines.append('name: *i' if where == 'name' else
                 'obstacles: [{type: *i, center: [1.0, 1.0], radius: 1.0}]')
    return WORLD_HEAD + '\n'.join(lines) + '\n'


def hostile_world_texts():
    """{name: text} of hostile world files (each must be refused)."""
    return {
        'laughs_name': billion_laughs('name'),
        'laughs_type': billion_laughs('type'),
        'deep_flow': '[' * 50000 + ']' * 50000,
        'deep_block': '- ' * 50000 + '1\n',
        'polygon_100k': WORLD_HEAD + 'obstacles:\n  - {type: polygon, points: [%s]}\n'
        % ','.join('[%d,%d]' % (i % 9, i % 7) for i in range(100000)),
        'python_tag': WORLD_HEAD + 'name: !!python/object/apply:os.system ["true"]\n',
        'nan_size': WORLD_HEAD.replace('[20.0, 20.0]', '[.nan, 20.0]'),
        'empty': '',
    }
