"""The navigation study's figures from a sweep folder: the rule bases alone and Bug2, per world.

``python -m uhlm_ros.experiments.rulebase OUT [--conditions rules_map,bug2] [--phase learn]``
reads ``OUT/cells/*.json`` (written by ``uhlm-experiments``) and prints, per condition and
world: success rate over every episode of the phase (with a 95 % Wilson interval), the median
path / straight line over the successes, contacts per metre (collision steps over metres
driven, all episodes) and the number of episodes. A last row per condition pools every world.
The rule base's targets (``rules_*``: success >= 0.95 in every world, median path / straight
<= 1.5) are checked and printed as met / not met; nothing is computed here but counting.
"""
import argparse
import glob
import json
import math
import os
import statistics
import sys

from uhlm_ros.experiments.stats import wilson_ci


def load_episodes(out_dir, phase='learn'):
    """{(condition, world): [episode row, ...]} of one phase from a sweep folder."""
    table = {}
    for path in sorted(glob.glob(os.path.join(out_dir, 'cells', '*.json'))):
        with open(path) as f:
            record = json.load(f)
        rows = record['phases'].get(phase, {}).get('episodes', [])
        table.setdefault((record['condition'], record['world']), []).extend(rows)
    return table


def figures(rows):
    """Success, its Wilson interval, median path ratio (successes), contacts per metre, n."""
    n = len(rows)
    ok = [r for r in rows if r['success']]
    metres = sum(r['path_length'] for r in rows)
    _, low, high = wilson_ci(len(ok), n)
    return dict(success=len(ok) / n if n else math.nan, low=low, high=high,
                median_ratio=statistics.median(r['path_ratio'] for r in ok) if ok else math.nan,
                contacts_per_m=sum(r['collisions'] for r in rows) / metres if metres else math.nan,
                episodes=n)


def table(out_dir, conditions, phase='learn'):
    """Lines of the report table (markdown) and whether the rules targets are met."""
    eps = load_episodes(out_dir, phase)
    worlds = sorted({w for _, w in eps})
    lines = ['| condition | world | success [95 % Wilson] | median path / straight '
             '(successes) | contacts per m | episodes |', '|---|---|---|---|---|---|']
    verdicts = []
    for c in conditions:
        pooled = []
        for w in worlds:
            rows = eps.get((c, w), [])
            if not rows:
                continue
            pooled.extend(rows)
            f = figures(rows)
            lines.append('| `%s` | %s | %.3f [%.3f, %.3f] | %.2f | %.3f | %d |' % (
                c, w, f['success'], f['low'], f['high'], f['median_ratio'],
                f['contacts_per_m'], f['episodes']))
            if c.startswith('rules'):
                verdicts.append(('rules success >= 0.95 in %s' % w, f['success'] >= 0.95))
        if pooled:
            f = figures(pooled)
            lines.append('| `%s` | **all** | %.3f [%.3f, %.3f] | %.2f | %.3f | %d |' % (
                c, f['success'], f['low'], f['high'], f['median_ratio'], f['contacts_per_m'],
                f['episodes']))
            if c.startswith('rules'):
                verdicts.append(('rules median path / straight <= 1.5, all worlds pooled',
                                 f['median_ratio'] <= 1.5))
    return lines, verdicts


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('out', help='a sweep folder (uhlm-experiments --out)')
    p.add_argument('--conditions', default='rules_boundary,rules_map,bug2')
    p.add_argument('--phase', default='learn', choices=('learn', 'frozen', 'unfrozen'))
    args = p.parse_args(argv)
    if not os.path.isdir(os.path.join(args.out, 'cells')):
        print('rulebase: %s has no cells/ folder' % args.out, file=sys.stderr)
        return 2
    lines, verdicts = table(args.out, args.conditions.split(','), args.phase)
    print('\n'.join(lines))
    for text, ok in verdicts:
        print('- %s: %s' % (text, 'met' if ok else 'NOT met'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
