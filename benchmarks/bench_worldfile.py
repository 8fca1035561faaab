"""Cost of refusing hostile world files: wall time and peak RSS growth per file.

    .venv/bin/python benchmarks/bench_worldfile.py [--repeat 3]

Each file is loaded in a fresh Python process (so the peak RSS, ``ru_maxrss``, belongs to that
one load): the figures are the best wall and CPU times of ``--repeat`` loads and the growth
of the peak RSS over the process's baseline after the imports (which includes libyaml's C
allocations, unlike tracemalloc). Printed side by side with the target (1 s, 50 MB) as
ratios; a valid 10,000-obstacle world and the shipped worlds are the reference of a successful
load.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

TARGET_S = 1.0
TARGET_MB = 50.0
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))
from fuzz.fuzz_common import hostile_world_texts, WORLD_HEAD as HEAD  # noqa: E402  (the tests')


def cases():
    """{name: file text}: the hostile files of the tests, the worst cases under the limits, and
    valid worlds for reference."""
    hostile = hostile_world_texts()
    return {
        'billion laughs in name': hostile['laughs_name'],
        'billion laughs in type': hostile['laughs_type'],
        '50,000-deep flow nesting': hostile['deep_flow'],
        '50,000-deep block nesting': hostile['deep_block'],
        '100,000-point polygon': hostile['polygon_100k'],
        '200,001 nodes (limit)': HEAD + 'obstacles: [%s]\n'
        % ','.join('[%s]' % ','.join('0' * 10000) for _ in range(25)),
        '1 MB + 1 comment': HEAD + '#' * (1 << 20),
        '10,001 circles': HEAD + _circles(10001),
        'valid: 10,000 circles': HEAD + _circles(10000),
        'valid: 10,000 triangles': HEAD + _triangles(10000),
        '10,000 triangles, bad start': HEAD.replace('[2.0, 2.0, 0.0]', '[14.9995, 10.002, 0]')
        + _triangles(10000),
    }


def _circles(n):
    """``n`` tiny circles in a row from x = 5 m, 1 mm apart."""
    return 'obstacles:\n' + ''.join(
        '  - {type: circle, center: [%.3f, 10.0], radius: 0.001}\n' % (5 + i * 1e-3)
        for i in range(n))


def _triangles(n):
    """``n`` small triangles in a row from x = 5 m; the last one ends near x = 15 m."""
    return 'obstacles:\n' + ''.join(
        '  - {type: polygon, points: [[%.4f, 10], [%.4f, 10], [%.4f, 10.01]]}\n'
        % (5 + i * 1e-3, 5.0009 + i * 1e-3, 5 + i * 1e-3) for i in range(n))


_CHILD = r'''
import json, resource, sys, time
from sim_node.worldfile import load_world, WorldError
path, repeat = sys.argv[1], int(sys.argv[2])
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
best, cpu, outcome = float('inf'), float('inf'), ''
for _ in range(repeat):
    t, c = time.perf_counter(), time.process_time()
    try:
        spec = load_world(path)
        outcome = 'loaded, %d obstacles' % len(spec.obstacles)
    except WorldError as exc:
        outcome = str(exc)
    best = min(best, time.perf_counter() - t)
    cpu = min(cpu, time.process_time() - c)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps(dict(seconds=best, cpu=cpu, mb=(peak - base) / 1024.0, outcome=outcome)))
'''


def measure(path, repeat):
    out = subprocess.run([sys.executable, '-c', _CHILD, path, str(repeat)], check=True,
                         capture_output=True, text=True, timeout=600).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for i, (name, text) in enumerate(cases().items()):
            paths[name] = os.path.join(tmp, 'case%d.yaml' % i)
            with open(paths[name], 'w') as f:
                f.write(text)
        paths['/dev/zero'] = '/dev/zero'
        for name in ('one_obstacle', 'cluttered'):
            paths['shipped: ' + name] = name
        for name, path in paths.items():
            size = os.path.getsize(path) if os.path.isfile(path) else math.nan
            rows.append((name, size, measure(path, args.repeat)))
    # CPU time beside wall time: on a loaded shared machine the wall time also counts the
    # time the process waited for a core; the CPU time is what the load itself costs.
    header = ('file', 'bytes', 'time s', 'x 1 s', 'CPU s', 'x 1 s', 'RSS+ MB', 'x 50 MB',
              'outcome')
    print('%-28s %9s %9s %8s %9s %8s %9s %8s  %s' % header)
    for name, size, m in rows:
        print('%-28s %9s %9.4f %8.3f %9.4f %8.3f %9.1f %8.3f  %s' % (
            name, '-' if math.isnan(size) else '%d' % size, m['seconds'],
            m['seconds'] / TARGET_S, m['cpu'], m['cpu'] / TARGET_S, m['mb'],
            m['mb'] / TARGET_MB, m['outcome'][:70]))


if __name__ == '__main__':
    main()
