"""Shared helpers of the model library: argument checks, seeding, the per-step report."""
from dataclasses import dataclass
import inspect
import math
import operator

import numpy as np

AWARDS = (-1, 0, 1)
# Positions (m) are clipped to +-MAX_COORDINATE (1e6 m, a thousand times the largest world)
# before any difference is taken, so distances stay finite for any finite input.
MAX_COORDINATE = 1e6


@dataclass(frozen=True)
class StepInfo:
    """What one `learn(x, award, y)` call did (the same shape for every learner).

    branch: which branch of the procedure ran (see each learner's docstring).
    created: a new cluster was created. cluster: index of the created or recognised cluster, -1 if
    none. cluster_award: award stored with that cluster (0 if none). trained: 'ebp', 'ebpp' or
    None. vigilance: r after the step (nan for learners without one). distance: minimal
    distance to the existing cluster centres before the step (inf with no cluster, nan for
    learners without clusters). memory_left: remaining memory steps (MLP-RL only).
    action: the executed action credited (-1 if none). td_error: the TD error of the completed
    transition (nan if none completed). value: the value of the credited situation after the
    step (nan for learners without values).
    """

    branch: str
    created: bool = False
    cluster: int = -1
    cluster_award: int = 0
    trained: object = None
    vigilance: float = math.nan
    distance: float = math.nan
    memory_left: int = 0
    action: int = -1
    td_error: float = math.nan
    value: float = math.nan


def make_rng(seed):
    """Return a numpy Generator from an int, None or an existing Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
        if seed is not None and seed < 0:
            raise ValueError('seed must be a non-negative int, None or a numpy Generator')
        return np.random.default_rng(seed)
    raise ValueError('seed must be an int, None or a numpy.random.Generator, got %r' % (seed,))


def clip_coordinate(value):
    """A position coordinate (m) clipped to [-MAX_COORDINATE, MAX_COORDINATE]; NaN stays NaN."""
    return min(max(float(value), -MAX_COORDINATE), MAX_COORDINATE)


def check_positive_int(name, value, minimum=1):
    """Return value as int, raising ValueError unless it is an integer >= minimum."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError('%s must be an integer, got %r' % (name, value))
    if value < minimum:
        raise ValueError('%s must be >= %d, got %d' % (name, minimum, value))
    return int(value)


def check_real(name, value, minimum=None, strict=False, allow_inf=False):
    """Return value as float; ValueError if not a finite real or below `minimum`."""
    if isinstance(value, bool):
        raise ValueError('%s must be a real number, got %r' % (name, value))
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError('%s must be a real number, got %r' % (name, value)) from None
    if math.isnan(out) or (math.isinf(out) and not allow_inf):
        raise ValueError('%s must be finite, got %r' % (name, value))
    if minimum is not None:
        if strict and not out > minimum:
            raise ValueError('%s must be > %g, got %g' % (name, minimum, out))
        if not strict and not out >= minimum:
            raise ValueError('%s must be >= %g, got %g' % (name, minimum, out))
    return out


def check_choice(name, value, choices):
    """Return value if it is one of `choices`, else raise ValueError listing them."""
    if value not in choices:
        raise ValueError('%s must be one of %s, got %r' % (name, ', '.join(choices), value))
    return value


def check_vector(name, value, width):
    """Return a finite float64 1-D vector of length `width` (a fresh copy is not guaranteed)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (width,):
        raise ValueError('%s must have shape (%d,), got %s' % (name, width, arr.shape))
    # fast path: a finite dot product proves all entries finite; else check exactly
    if not math.isfinite(np.dot(arr, arr)) and not np.isfinite(arr).all():
        raise ValueError('%s contains NaN or inf' % name)
    return arr


def check_batch(name, value, width):
    """Return (array, was_1d): a finite float64 (n, width) array from a vector or a batch."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        arr2, was_1d = arr[None, :], True
    elif arr.ndim == 2:
        arr2, was_1d = arr, False
    else:
        raise ValueError('%s must be 1-D or 2-D, got %d dimensions' % (name, arr.ndim))
    if arr2.shape[1] != width:
        raise ValueError('%s must have width %d, got %d' % (name, width, arr2.shape[1]))
    if not np.isfinite(arr2).all():
        raise ValueError('%s contains NaN or inf' % name)
    return arr2, was_1d


def check_award(award):
    """Return the award as an int in {-1, 0, +1}; ValueError for anything else (NaN, 0.5...)."""
    try:
        value = float(award)
    except (TypeError, ValueError):
        raise ValueError('award must be -1, 0 or +1, got %r' % (award,)) from None
    if value == 1.0:
        return 1
    if value == -1.0:
        return -1
    if value == 0.0:
        return 0
    raise ValueError('award must be -1, 0 or +1, got %r' % (award,))


def nest(prefix, state):
    """The arrays of a part's state under ``prefix.`` (for one flat .npz)."""
    return {prefix + '.' + key: value for key, value in state.items()}


def unnest(prefix, state):
    """The arrays stored under ``prefix.``, with the prefix removed."""
    head = prefix + '.'
    return {key[len(head):]: value for key, value in state.items() if key.startswith(head)}


def part_property(part, attr, doc=None):
    """A read-only property: ``attr`` of the model's part ``part`` (the attribute holding it)."""
    return property(operator.attrgetter(part + '.' + attr), doc=doc)


def store_params(model, given):
    """scikit-learn style: keep every constructor argument of ``model`` as given (``given``:
    the constructor's ``locals()``); checks happen where the fitted state is built."""
    for name in inspect.signature(type(model).__init__).parameters:
        if name != 'self':
            setattr(model, name, given[name])
