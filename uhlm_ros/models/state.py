"""Save and load models as one versioned .npz file (no pickle).

File layout (np.savez, every entry a plain array):
  __format__   'uhlm_ros.models'           identifies our files
  __version__  FORMAT_VERSION (int)
  __kind__     class name, e.g. 'MLPARTRL'
  __params__   1-element string array: the constructor arguments as JSON
  __rng__      1-element string array: JSON of the bit-generator state ('' if none)
  <name>       learned arrays (weights 'mlp.W0', ART-2 'art.centers', 'awards', 'r', ...)
Nested teachers (MLPART2) add 'teacher.__kind__' / 'teacher.__params__' and 'teacher.<name>'.

save_model writes a temporary file in the target's directory and os.replace()s it, so a failed
save leaves any previous file intact. load_model opens read-only with allow_pickle=False and
raises ModelFileError (a ValueError naming the file) for a missing, truncated, foreign or
wrong-version file.
"""
import json
import os
import re
import tempfile
import zipfile

import numpy as np

FORMAT = 'uhlm_ros.models'
FORMAT_VERSION = 1


class ModelFileError(ValueError):
    """A model file is missing, unreadable, foreign, of another version or inconsistent."""

    def __init__(self, path, reason):
        self.path = os.fspath(path)
        self.reason = reason
        super().__init__('%s: %s' % (self.path, reason))


# kind name -> model class, filled by @model_kind in each model module (this module imports
# none of them, so there is no import circle; importing it imports the uhlm_ros.models package
# first, which defines every kind).
KINDS = {}


def model_kind(cls):
    """Class decorator: make ``cls`` (with a ``_kind`` name) loadable by load_model."""
    KINDS[cls._kind] = cls
    return cls


def _registry():
    return dict(KINDS)


def encode_json(value):
    """json.dumps ``default`` for generator states (arrays, numpy ints)."""
    if isinstance(value, np.ndarray):
        return {'__ndarray__': value.tolist(), 'dtype': str(value.dtype)}
    if isinstance(value, np.integer):
        return int(value)
    raise TypeError('cannot store %r' % type(value))


def decode_json(obj):
    """json.loads ``object_hook`` undoing :func:`encode_json`."""
    if '__ndarray__' in obj:
        return np.array(obj['__ndarray__'], dtype=obj['dtype'])
    return obj


def _rng_of(model):
    rng = getattr(model, 'rng_', None)
    if rng is None and hasattr(model, 'mlp_'):
        rng = model.mlp_.rng_
    return rng


def _to_arrays(model, prefix=''):
    arrays = {prefix + '__kind__': np.array(model._kind),
              prefix + '__params__': np.array([json.dumps(model.get_params())])}
    for key, value in model._get_state().items():
        arrays[prefix + key] = np.asarray(value)
    return arrays


def temporary_pattern(path):
    """A regex matching exactly the names of the temporary files a save of ``path`` writes.

    ``'.' + basename + '.' + mkstemp's 8 random characters + '.tmp'`` in the target's folder:
    a file matching it is provably a leftover of an interrupted save of this very file.
    """
    return re.compile(r'\.%s\.[a-z0-9_]{8}\.tmp\Z' % re.escape(os.path.basename(path)))


def clean_temporaries(path):
    """Remove leftovers of interrupted saves of ``path`` (a SIGKILL during a save); return them.

    Called at start by the controller, before anything saves: a save in progress of another
    process writing the same file would be lost, but two writers of one model file are a
    misconfiguration anyway.
    """
    folder = os.path.dirname(os.path.abspath(path))
    pattern = temporary_pattern(path)
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        if pattern.match(name):
            try:
                os.unlink(os.path.join(folder, name))
                removed.append(name)
            except OSError:
                pass
    return removed


def atomic_write(path, write):
    """Call ``write(handle)`` on a temporary file beside ``path``, fsync, os.replace it there.

    A failure or a kill at any moment leaves the previous ``path`` intact; a kill leaves at most
    one temporary file (see :func:`temporary_pattern`), which :func:`clean_temporaries` removes.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp',
                               dir=directory)
    try:
        with os.fdopen(fd, 'wb') as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def save_model(model, path, extra=None):
    """Write `model` to `path` atomically (temp file in the same directory + os.replace).

    ``extra`` ({entry: array}, names of their own) is stored beside the model's entries: another
    part of a run's state, which load_model leaves alone."""
    path = os.fspath(path)
    arrays = _to_arrays(model)
    rng = _rng_of(model)
    rng_json = json.dumps(rng.bit_generator.state, default=encode_json) if rng is not None else ''
    arrays['__rng__'] = np.array([rng_json])
    arrays['__format__'] = np.array(FORMAT)
    arrays['__version__'] = np.array(FORMAT_VERSION)
    teacher = getattr(model, 'teacher_', None)
    if teacher is not None:
        arrays.update(_to_arrays(teacher, 'teacher.'))
    clash = sorted(set(extra or {}) & set(arrays))
    if clash:
        raise ValueError('extra entries %s would clash with the model\'s own' % ', '.join(clash))
    arrays.update({k: np.asarray(v) for k, v in (extra or {}).items()})
    atomic_write(path, lambda handle: np.savez(handle, **arrays))


def _string(arrays, key, path):
    if key not in arrays:
        raise ModelFileError(path, 'not a uhlm_ros model file (no %s entry)' % key)
    value = arrays[key]
    if value.dtype.kind != 'U':
        raise ModelFileError(path, 'entry %s is not a string' % key)
    return str(value.reshape(-1)[0]) if value.size else ''


def _build(arrays, prefix, path, registry):
    kind = _string(arrays, prefix + '__kind__', path)
    if kind not in registry:
        raise ModelFileError(path, 'unknown model kind %r' % kind)
    try:
        params = json.loads(_string(arrays, prefix + '__params__', path))
        if 'hidden' in params:
            params['hidden'] = tuple(params['hidden'])
        if prefix == '' and 'teacher' in params:
            params['teacher'] = (_build(arrays, 'teacher.', path, registry)
                                 if params['teacher'] else None)
        model = registry[kind](**params)
        state = {key[len(prefix):]: arrays[key] for key in arrays
                 if key.startswith(prefix) and not key.startswith(prefix + '__')
                 and not (prefix == '' and key.startswith('teacher.'))}
        model._set_state(state)
    except ModelFileError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise ModelFileError(path, 'inconsistent %s model: %s' % (kind, exc)) from None
    return model


def read_npz(path, error=None, what='model'):
    """{entry: array} of the .npz file ``path`` (no pickle); ``error`` (a ModelFileError class,
    default ModelFileError) naming the file when it is missing, not an archive or unreadable."""
    error = ModelFileError if error is None else error
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise error(path, 'no such %s file' % what)
    try:
        npz = np.load(path, allow_pickle=False)
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise error(path, 'not an .npz archive')
        with npz:
            return {key: npz[key] for key in npz.files}
    except ModelFileError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise error(path, 'unreadable or truncated %s file (%s)' % (what, exc)) from None


def load_model(path):
    """Read a model written by save_model; returns an instance of the saved class."""
    path = os.fspath(path)
    arrays = read_npz(path)
    if _string(arrays, '__format__', path) != FORMAT:
        raise ModelFileError(path, 'not a uhlm_ros model file')
    version = arrays.get('__version__')
    if version is None or version.shape != () or version.dtype.kind not in 'iu':
        raise ModelFileError(path, 'missing format version')
    if int(version) != FORMAT_VERSION:
        raise ModelFileError(path, 'format version %d, this code reads version %d'
                             % (int(version), FORMAT_VERSION))
    registry = _registry()
    model = _build(arrays, '', path, registry)
    rng_json = _string(arrays, '__rng__', path)
    rng = _rng_of(model)
    if rng_json and rng is not None:
        try:
            state = json.loads(rng_json, object_hook=decode_json)
            if state.get('bit_generator') != rng.bit_generator.__class__.__name__:
                bit_generator = getattr(np.random, state['bit_generator'])()
                rng = np.random.Generator(bit_generator)
                _set_rng(model, rng)
            rng.bit_generator.state = state
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise ModelFileError(path, 'bad random generator state (%s)' % exc) from None
    return model


def _set_rng(model, rng):
    if hasattr(model, 'mlp_'):
        model.mlp_.rng_ = rng
    else:
        model.rng_ = rng
