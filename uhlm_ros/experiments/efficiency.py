"""Sample efficiency: success against environment steps, steps to 90 %, and the study's report.

A run is one seed of one condition in one world; its learning phase is a sequence of episodes,
each ending at a cumulative count of environment steps (control periods, the same count for
every learner). Definitions, over the run's learning episodes in order:

* **success at t**: the success rate of the last ``WINDOW`` (20) episodes that ended by step t
  (fewer at the start: all that ended); not measured (NaN) when no episode ended by t or the
  run's budget stops short of t;
* **steps to 90 %**: the cumulative steps at the end of the first episode at which the last
  ``WINDOW`` episodes reached ``LEVEL`` (90 %) success; a run that never gets there is
  *censored* at its budget (``None``). Paired differences put the budget in for a censored run,
  so a difference with a censored run is a bound, and the tables say how many were censored;
* **success final**: the success rate of the last ``WINDOW`` learning episodes;
* **frozen** and **held-out**: success of the frozen phases (new starts in the same world;
  each held-out world).
"""
import csv
import math
import os

from uhlm_ros.experiments.stats import fmt_ci, mean_ci, paired_comparison

WINDOW = 20
LEVEL = 0.9
CHECKPOINTS = (10000, 50000, 200000)


def episode_ends(rows):
    """(cumulative steps at each episode's end, successes) of a run's learning rows."""
    ends, wins, total = [], [], 0
    for r in rows:
        total += int(r['steps'])
        ends.append(total)
        wins.append(1.0 if r['success'] else 0.0)
    return ends, wins


def steps_to_level(ends, wins, level=LEVEL, window=WINDOW):
    """Cumulative steps at which the last ``window`` episodes first reached ``level``
    success; None when never (censored)."""
    need = level * window - 1e-9
    run = sum(wins[:window])
    for e in range(window, len(wins) + 1):
        if e > window:
            run += wins[e - 1] - wins[e - 1 - window]
        if run >= need:
            return ends[e - 1]
    return None


def success_at(ends, wins, t, budget=None, window=WINDOW):
    """Success rate of the last ``window`` episodes ended by step ``t``; NaN when none ended by
    then or ``t`` lies beyond the run's ``budget`` (default: its last episode's end)."""
    if not ends or t > max(budget or 0, ends[-1]):
        return math.nan
    k = 0
    while k < len(ends) and ends[k] <= t:
        k += 1
    if k == 0:
        return math.nan
    part = wins[max(0, k - window):k]
    return sum(part) / len(part)


def _success(rows):
    return sum(1.0 for r in rows if r['success']) / len(rows) if rows else math.nan


def run_metrics(record, budget):
    """The efficiency metrics of one cell record (see the module docstring)."""
    learn = record['phases']['learn']['episodes']
    ends, wins = episode_ends(learn)
    out = dict(episodes=len(learn), steps=ends[-1] if ends else 0)
    reached = steps_to_level(ends, wins)
    out['steps_to_90'] = reached
    for t in CHECKPOINTS:
        out['success_at_%d' % t] = success_at(ends, wins, t, budget) if t <= budget \
            else math.nan
    out['success_final'] = sum(wins[-WINDOW:]) / len(wins[-WINDOW:]) if wins else math.nan
    phases = record['phases']
    out['frozen'] = _success(phases.get('frozen', {}).get('episodes', []))
    held = phases.get('held_out', {}).get('episodes', [])
    worlds = sorted({r['eval_world'] for r in held})
    per_world = [_success([r for r in held if r['eval_world'] == w]) for w in worlds]
    out['held_out'] = sum(per_world) / len(per_world) if per_world else math.nan
    return out


def curve_points(budget, n=40, start=100):
    """Log-spaced step counts from ``start`` to ``budget`` (the x of the curves)."""
    start = min(start, budget)
    if budget <= start:
        return [budget]
    ratio = (budget / start) ** (1.0 / (n - 1))
    return sorted({int(round(start * ratio ** i)) for i in range(n)})


def curves(records, budget):
    """{(condition, world): [(t, mean, low, high, n)]}: success at t over seeds, t-interval
    clipped to [0, 1]."""
    xs = curve_points(budget)
    by = {}
    for rec in records:
        ends, wins = episode_ends(rec['phases']['learn']['episodes'])
        by.setdefault((rec['condition'], rec['world']), []).append((ends, wins))
    out = {}
    for key, runs in by.items():
        pts = []
        for t in xs:
            m, lo, hi, n = mean_ci([success_at(e, w, t, budget) for e, w in runs])
            if n:
                lo = m if math.isnan(lo) else max(0.0, lo)
                hi = m if math.isnan(hi) else min(1.0, hi)
                pts.append((t, m, lo, hi, n))
        out[key] = pts
    return out


def paired(metrics, a, b, metric, worlds, budget):
    """Paired comparison of ``metric`` between conditions a and b over the (world, seed) runs
    both have; steps_to_90 puts the budget in for a censored run. Returns the comparison dict
    with ``censored`` = (runs of a, runs of b) that never reached 90 %."""
    xa, xb, censored = {}, {}, [0, 0]
    for (c, w, s), m in metrics.items():
        if w not in worlds or c not in (a, b):
            continue
        v = m[metric]
        if metric == 'steps_to_90' and v is None:
            censored[0 if c == a else 1] += 1
            v = budget
        (xa if c == a else xb)[(w, s)] = v
    out = paired_comparison(xa, xb)
    out['censored'] = tuple(censored)
    return out


def _fmt_steps(values, budget):
    reached = [v for v in values if v is not None]
    n = len(values)
    if not reached:
        return 'not reached (0/%d)' % n
    reached.sort()
    median = reached[len(reached) // 2] if len(reached) % 2 else \
        (reached[len(reached) // 2 - 1] + reached[len(reached) // 2]) / 2.0
    return '%s (%d/%d reached)' % (_k(median), len(reached), n)


def _k(steps):
    return '%.0fk' % (steps / 1000.0) if steps >= 10000 else '%.1fk' % (steps / 1000.0)


def _fmt_rate(values):
    m, lo, hi, n = mean_ci(values)
    if not n:
        return 'n/a'
    return fmt_ci(m, max(0.0, lo) if not math.isnan(lo) else lo,
                  min(1.0, hi) if not math.isnan(hi) else hi)


def plot_curves(curve_data, conditions, worlds, settings, path):
    """Success vs environment steps (log x), one panel per setting and world, one line per
    condition with its band over seeds."""
    from uhlm_ros.experiments.plots import _colours, _figure
    fig = _figure(4.6 * len(worlds), 3.4 * len(settings) + 0.8)
    colours = _colours([c for _, cs in settings for c in cs])
    axes = []
    for i, (label, conds) in enumerate(settings):
        for j, w in enumerate(worlds):
            ax = fig.add_subplot(len(settings), len(worlds), i * len(worlds) + j + 1)
            axes.append(ax)
            for c in conds:
                pts = curve_data.get((c, w))
                if not pts:
                    continue
                x = [p[0] for p in pts]
                ax.plot(x, [p[1] for p in pts], color=colours[c], linewidth=1.3, label=c)
                ax.fill_between(x, [p[2] for p in pts], [p[3] for p in pts],
                                color=colours[c], alpha=0.15, linewidth=0)
            ax.set_xscale('log')
            ax.set_ylim(-0.03, 1.03)
            ax.axhline(LEVEL, color='grey', linewidth=0.6, linestyle=':')
            ax.set_title('%s: %s' % (w, label), fontsize=9)
            ax.set_xlabel('environment steps')
            ax.set_ylabel('success (last %d episodes)' % WINDOW)
            ax.grid(alpha=0.3)
            if j == len(worlds) - 1:
                ax.legend(fontsize=6, loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def write_report(out_dir, config, records, study, command='', elapsed=None, computed=None,
                 skipped=()):
    """efficiency.csv, curves.csv, efficiency_curves.png and report.md; the report path."""
    from uhlm_ros.experiments.cells import world_label
    budget = config.budget
    worlds = [world_label(w) for w in config.worlds]
    metrics = {(r['condition'], r['world'], r['seed']): run_metrics(r, budget)
               for r in records}
    keys = ('episodes', 'steps', 'steps_to_90') + tuple(
        'success_at_%d' % t for t in CHECKPOINTS) + ('success_final', 'frozen', 'held_out')
    with open(os.path.join(out_dir, 'efficiency.csv'), 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(('condition', 'world', 'seed') + keys)
        for k, m in sorted(metrics.items()):
            w.writerow(list(k) + ['' if m[x] is None else m[x] for x in keys])
    data = curves(records, budget)
    with open(os.path.join(out_dir, 'curves.csv'), 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(('condition', 'world', 'steps', 'success', 'ci95_low', 'ci95_high',
                    'n_runs'))
        for (c, wd), pts in sorted(data.items()):
            for p in pts:
                w.writerow([c, wd] + list(p))
    conditions = list(config.conditions)
    from uhlm_ros.experiments.registry import CONDITIONS
    settings = [('in charge (rules: none)',
                 [c for c in conditions if CONDITIONS[c].rules == 'none']),
                ("the paper's hybrid (rules: %s)" % 'simple',
                 [c for c in conditions if CONDITIONS[c].rules != 'none'])]
    settings = [s for s in settings if s[1]]
    plot = plot_curves(data, conditions, worlds, settings,
                       os.path.join(out_dir, 'efficiency_curves.png'))
    from uhlm_ros.experiments.report import report_header
    L = report_header('Sample efficiency report', command, elapsed, computed, len(records))
    L.append('- code fingerprint: `%s`; worlds: %s; held out (frozen, %d episodes each): %s'
             % (config.code, ', '.join(worlds), config.repeat,
                ', '.join(world_label(w) for w in config.held_out) or 'none'))
    L.append('- %d seeds; budget %d environment steps per run (control periods; the last '
             'episode runs to its end)' % (config.seeds, budget))
    L.append('- success at t: the last %d episodes ended by step t; steps to %d %%: the first '
             'episode end where the last %d reached it (median over the runs that did)'
             % (WINDOW, LEVEL * 100, WINDOW))
    if skipped:
        L.append('- %s' % '; '.join(skipped))
    L.append('')
    cols = ['steps to 90 %'] + ['success at %s' % _k(t) for t in CHECKPOINTS if t <= budget] \
        + ['success final', 'frozen', 'held-out frozen']
    for label, conds in settings:
        L.append('## %s' % label[0].upper() + label[1:])
        L.append('')
        L.append('Over the worlds %s (runs = worlds x seeds).' % ', '.join(worlds))
        L.append('')
        L.append('| condition | ' + ' | '.join(cols) + ' |')
        L.append('|---|' + '---|' * len(cols))
        for c in conds:
            ms = [m for (cc, _, _), m in metrics.items() if cc == c]
            if not ms:
                continue
            row = [_fmt_steps([m['steps_to_90'] for m in ms], budget)]
            row += [_fmt_rate([m['success_at_%d' % t] for m in ms])
                    for t in CHECKPOINTS if t <= budget]
            row += [_fmt_rate([m[k] for m in ms]) for k in ('success_final', 'frozen',
                                                            'held_out')]
            L.append('| %s | %s |' % (c, ' | '.join(row)))
        L.append('')
    pairs = [p for p in study.pairs if p[0] in conditions and p[1] in conditions]
    if pairs:
        L.append('## Paired differences (a - b over shared world x seed runs, 95 % t '
                 'interval)')
        L.append('')
        L.append('| a | b | metric | mean difference [95 % CI] | n | censored (a, b) | '
                 'verdict |')
        L.append('|---|---|---|---|---|---|---|')
        for a, b, metric, higher in pairs:
            cmp = paired(metrics, a, b, metric, worlds, budget)
            if not cmp['n']:
                continue
            verdict = cmp['verdict']
            if cmp['censored'] == (cmp['n'], cmp['n']):
                verdict = 'neither reached it: not compared'
            elif verdict != 'no difference':
                better = (verdict == 'a>b') == higher
                verdict = '%s better' % (a if better else b)
            L.append('| %s | %s | %s | %s | %d | %d, %d | %s |' % (
                a, b, metric, fmt_ci(cmp['mean'], cmp['low'], cmp['high'],
                                     0 if metric == 'steps_to_90' else 2), cmp['n'],
                cmp['censored'][0], cmp['censored'][1], verdict))
        L.append('')
    L.append('![success against environment steps](%s)' % os.path.basename(plot))
    L.append('')
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w') as f:
        f.write('\n'.join(L))
    return path
