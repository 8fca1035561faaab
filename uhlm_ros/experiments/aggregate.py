"""From cell records to tables: per-episode rows, per-run means, intervals, curves, efficiency.

The unit of every interval is one run (a seed of a world): its episodes are averaged first.
``path_ratio`` is averaged over successful episodes only (a timed-out path has no meaning as a
detour); runs without a success drop out of that metric (its n shows how many remain).

A world of several robots: its rows carry the robot's name in ``robot`` (the column is written
only when a sweep has such a world, '' for one-robot worlds); a run is still one seed of a
world, its robots' episodes pooled in the run's means, the learning curves and the repeat
figures, while a robot's own sequence of episodes counts in the sample efficiency (one entry
per seed and robot) and in the comparison of identical episodes.
"""
import math

from uhlm_ros.experiments.stats import (censored_median, episodes_to_criterion, mean_ci,
                                        wilson_ci)

METRICS = ('success', 'steps', 'path_ratio', 'collisions', 'turns_per_m', 'clusters_created',
           'wall_time')
METRIC_LABELS = {
    'success': 'success rate', 'steps': 'steps per episode',
    'path_ratio': 'path / straight line (successes)', 'collisions': 'collision steps',
    'turns_per_m': 'turns per metre', 'clusters_created': 'clusters created per episode',
    'wall_time': 'wall time per episode (s)'}
EPISODE_COLUMNS = ('condition', 'world', 'seed', 'phase', 'episode', 'outcome', 'success',
                   'steps', 'path_length', 'straight_line', 'path_ratio', 'collisions', 'turns',
                   'turns_per_m', 'clusters_created', 'clusters_total', 'awards_pos',
                   'awards_neg', 'wall_time')


def _num(v):
    if v is None:
        return math.nan
    if isinstance(v, bool):
        return 1.0 if v else 0.0
    return float(v)


def episode_rows(records):
    """One flat dict per episode of every phase of every cell."""
    out = []
    for r in records:
        for phase, data in r['phases'].items():
            for e in data['episodes']:
                row = dict(condition=r['condition'], world=r['world'], seed=r['seed'],
                           phase=phase)
                row.update({k: e.get(k) for k in EPISODE_COLUMNS if k in e})
                if 'robot' in e:
                    row['robot'] = e['robot']
                out.append(row)
    return out


def episode_columns(rows):
    """EPISODE_COLUMNS, with ``robot`` after ``seed`` when a row comes from a world of several
    robots (a sweep of one-robot worlds writes the columns it always did)."""
    if not any(row.get('robot') for row in rows):
        return EPISODE_COLUMNS
    i = EPISODE_COLUMNS.index('seed') + 1
    return EPISODE_COLUMNS[:i] + ('robot',) + EPISODE_COLUMNS[i:]


def run_means(rows, phase='learn'):
    """{(condition, world, seed): {metric: mean over the run's episodes}} for one phase."""
    groups = {}
    for row in rows:
        if row['phase'] == phase:
            groups.setdefault((row['condition'], row['world'], row['seed']), []).append(row)
    out = {}
    for key, eps in groups.items():
        means = {}
        for m in METRICS:
            pool = [e for e in eps if e['success']] if m == 'path_ratio' else eps
            vals = [_num(e[m]) for e in pool if not math.isnan(_num(e[m]))]
            means[m] = sum(vals) / len(vals) if vals else math.nan
        means['episodes'] = len(eps)
        out[key] = means
    return out


def _clip(stat, metric):
    """Clip an interval to the metric's range: rates to [0, 1], everything else to >= 0."""
    mean, low, high, n = stat
    top = 1.0 if metric == 'success' else math.inf
    if not math.isnan(low):
        low, high = max(0.0, low), min(top, high)
    return mean, low, high, n


def summarise(means, conditions, groups):
    """{(condition, group): {metric: (mean, low, high, n)}}; ``groups`` maps name -> worlds."""
    out = {}
    for c in conditions:
        for g, worlds in groups.items():
            runs = [v for (cc, w, _), v in means.items() if cc == c and w in worlds]
            out[(c, g)] = {m: _clip(mean_ci([r[m] for r in runs]), m) for m in METRICS}
    return out


def _learning_rows(rows, conditions, worlds):
    """{(condition, world): the learning-phase rows of that pair, in order} for every pair."""
    return {(c, w): [row for row in rows if row['phase'] == 'learn' and row['condition'] == c
                     and row['world'] == w]
            for c in conditions for w in worlds}


def learning_curves(rows, conditions, worlds):
    """{(condition, world): [(episode, p, low, high, n), ...]}: success vs learning episode,
    with a Wilson interval over the seeds."""
    out = {}
    for cell, learning in _learning_rows(rows, conditions, worlds).items():
        by_ep = {}
        for row in learning:
            by_ep.setdefault(int(row['episode']), []).append(bool(row['success']))
        out[cell] = [(ep + 1,) + wilson_ci(sum(v), len(v)) + (len(v),)
                     for ep, v in sorted(by_ep.items())]
    return out


def sample_efficiency(rows, conditions, worlds, window=10, rate=0.9):
    """{(condition, world): dict(per_seed, median, reached, n, horizon)}; ``per_seed`` is keyed
    by seed, or by (seed, robot) in a world of several robots."""
    out = {}
    for cell, learning in _learning_rows(rows, conditions, worlds).items():
        seqs = {}           # one sequence per seed (and robot, in a world of several)
        for row in learning:
            key = (row['seed'], row['robot']) if row.get('robot') else row['seed']
            seqs.setdefault(key, []).append((int(row['episode']), bool(row['success'])))
        per_seed = {}
        horizon = 0
        for seed, seq in sorted(seqs.items()):
            seq.sort()
            horizon = max(horizon, len(seq))
            per_seed[seed] = episodes_to_criterion([s for _, s in seq], window, rate)
        med, reached, n = censored_median(list(per_seed.values()), horizon)
        out[cell] = dict(per_seed=per_seed, median=med, reached=reached, n=n, horizon=horizon)
    return out


def repeat_summary(records, conditions, worlds):
    """{(condition, world): figures of the 'repeat from new start positions' protocol}."""
    out = {}
    for c in conditions:
        for w in worlds:
            rs = [r for r in records if r['condition'] == c and r['world'] == w
                  and 'frozen' in r['phases']]
            if not rs:
                continue

            def phase_mean(r, phase, metric):
                eps = r['phases'][phase]['episodes']
                return sum(_num(e[metric]) for e in eps) / len(eps) if eps else math.nan

            out[(c, w)] = dict(
                learn_success=_clip(mean_ci([phase_mean(r, 'learn', 'success') for r in rs]),
                                    'success'),
                frozen_success=_clip(mean_ci([phase_mean(r, 'frozen', 'success') for r in rs]),
                                     'success'),
                unfrozen_success=_clip(mean_ci([phase_mean(r, 'unfrozen', 'success')
                                                for r in rs]), 'success'),
                clusters_learn=_clip(
                    mean_ci([sum(e['clusters_created'] for e in r['phases']['learn']['episodes'])
                             for r in rs]), 'count'),
                clusters_learn_first=_clip(mean_ci([_learn_clusters(r, first=True)
                                                    for r in rs]), 'count'),
                clusters_learn_last=_clip(mean_ci([_learn_clusters(r, first=False)
                                                   for r in rs]), 'count'),
                clusters_needed_frozen=_clip(mean_ci([
                    r['phases']['frozen'].get('clusters_needed', 0) for r in rs]), 'count'),
                clusters_new_unfrozen=_clip(mean_ci([sum(e['clusters_created'] for e in
                                                         r['phases']['unfrozen']['episodes'])
                                                     for r in rs]), 'count'),
                no_new_cluster=sum(1 for r in rs if sum(
                    e['clusters_created'] for e in r['phases']['unfrozen']['episodes']) == 0),
                n=len(rs))
    return out


def _learn_clusters(record, first):
    """Clusters created in the first (or last) learning episodes of a cell, as many as its
    unfrozen phase has; each robot's own episodes in a world of several, summed."""
    def by_robot(phase):
        groups = {}
        for e in record['phases'][phase]['episodes']:
            groups.setdefault(e.get('robot', ''), []).append(e)
        return groups

    unfrozen = by_robot('unfrozen')
    total = 0
    for robot, eps in by_robot('learn').items():
        k = len(unfrozen.get(robot, ()))
        part = eps[:k] if first else eps[len(eps) - k:]
        total += sum(e['clusters_created'] for e in part)
    return total


def identical_episodes(rows, condition, reference):
    """(n identical, n compared): learning episodes of ``condition`` whose outcome, steps and
    path length equal those of ``reference`` for the same world, seed and episode."""
    def key(r):
        return (r['world'], r['seed'], r.get('robot', ''), r['episode'])

    def value(r):
        return (r['outcome'], r['steps'], round(float(r['path_length']), 6))

    ref = {key(r): value(r) for r in rows
           if r['phase'] == 'learn' and r['condition'] == reference}
    same = n = 0
    for r in rows:
        if r['phase'] == 'learn' and r['condition'] == condition and key(r) in ref:
            n += 1
            same += value(r) == ref[key(r)]
    return same, n


def paired_table(means, a, b, metric, worlds):
    """{world: paired_comparison of a - b} over the seeds both conditions ran in that world
    (``means`` from :func:`run_means`); worlds where either did not run are left out."""
    from uhlm_ros.experiments.stats import paired_comparison
    out = {}
    for w in worlds:
        xa = {s: v[metric] for (c, ww, s), v in means.items() if c == a and ww == w}
        xb = {s: v[metric] for (c, ww, s), v in means.items() if c == b and ww == w}
        if xa and xb:
            out[w] = paired_comparison(xa, xb)
    return out
