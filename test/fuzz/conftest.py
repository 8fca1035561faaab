"""Hypothesis profiles of the fuzz suite.

* ``quick`` (default; the normal test command and CI): a few dozen derandomized examples per
  entry point, so every run tries the same cases (reproducible without a seed) in seconds.
* ``long`` (``make fuzz``): FUZZ_LONG_EXAMPLES examples per entry point from the seed in
  ``UHLM_FUZZ_SEED`` (``make fuzz`` picks and prints one; ``make fuzz FUZZ_SEED=N`` replays a
  run). A failure prints the seed and Hypothesis's ``@reproduce_failure`` blob.

``UHLM_FUZZ_PROFILE`` selects the profile, ``UHLM_FUZZ_EXAMPLES`` overrides the example count.
Node-level fuzzing (in-process nodes on an isolated Context, ``ros_context`` of test/conftest.py)
goes into more ``test_fuzz_*_node.py`` modules that use the same profiles and the checks of
``fuzz_common``.
"""
import os

from hypothesis import HealthCheck, settings

QUICK_EXAMPLES = 40
LONG_EXAMPLES = 10_000
PROFILE = os.environ.get('UHLM_FUZZ_PROFILE', 'quick')
SEED = os.environ.get('UHLM_FUZZ_SEED')

_COMMON = dict(deadline=None, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.large_base_example,
                                      HealthCheck.filter_too_much])
_EXAMPLES = os.environ.get('UHLM_FUZZ_EXAMPLES')
settings.register_profile('quick', max_examples=int(_EXAMPLES or QUICK_EXAMPLES),
                          derandomize=True, **_COMMON)
settings.register_profile('long', max_examples=int(_EXAMPLES or LONG_EXAMPLES),
                          derandomize=False, **_COMMON)
settings.load_profile(PROFILE)


def pytest_report_header(config):
    return 'uhlm fuzz: profile %s, %d examples per entry point, seed %s' % (
        PROFILE, settings.get_profile(PROFILE).max_examples,
        SEED if SEED is not None else 'derandomized' if PROFILE == 'quick' else 'random')
