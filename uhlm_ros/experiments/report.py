"""The sweep's folder: CSV tables, PNG plots and report.md (with computed claim checks)."""
import csv
import datetime
import math
import os

from uhlm_ros.experiments.aggregate import (episode_columns, episode_rows, identical_episodes,
                                            learning_curves,
                                            METRIC_LABELS, METRICS, paired_table,
                                            repeat_summary, run_means, sample_efficiency,
                                            summarise)
from uhlm_ros.experiments.cells import world_label
from uhlm_ros.experiments.plots import WORLD_FILES, write_plots
from uhlm_ros.experiments.registry import CONDITIONS, HELD_OUT_WORLDS, study_of
from uhlm_ros.experiments.stats import fmt_ci

# The conditions of the trajectory grid plot, when swept (else the first four).
GRID_CONDITIONS = ('mlp_art_rl_1', 'mlp_1', 'qlearning_simple', 'rules_simple', 'rules_map',
                   'uhlm_memory', 'uhlm_map', 'bug2')
DIGITS = {'success': 2, 'steps': 0, 'path_ratio': 2, 'collisions': 1, 'turns_per_m': 2,
          'clusters_created': 2, 'wall_time': 3}


def world_groups(worlds):
    """{'tuning': ..., 'held-out': ..., 'all': ...} restricted to the swept worlds."""
    held = tuple(w for w in worlds if w in HELD_OUT_WORLDS)
    tune = tuple(w for w in worlds if w not in HELD_OUT_WORLDS)
    groups = {}
    if tune:
        groups['tuning'] = tune
    if held:
        groups['held-out'] = held
    groups['all'] = tuple(worlds)
    return groups


def _write_csv(path, header, rows):
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in rows:
            w.writerow(['' if (isinstance(v, float) and math.isnan(v)) else v for v in row])


def _cell(stat, metric):
    mean, low, high, _ = stat
    return fmt_ci(mean, low, high, DIGITS[metric])


def compare(summary, a, b, metric, group, higher_is_better=True):
    """Verdict for 'a is better than b' on a metric: 'holds', 'does not hold' (b better) or
    'inconclusive' (95% intervals overlap or missing), with the figures."""
    sa, sb = summary.get((a, group), {}).get(metric), summary.get((b, group), {}).get(metric)
    if sa is None or sb is None:
        return 'inconclusive', 'not run'
    text = '%s %s vs %s %s' % (a, _cell(sa, metric), b, _cell(sb, metric))
    if any(math.isnan(v) for v in (sa[1], sa[2], sb[1], sb[2])):
        return 'inconclusive', text
    better = (sa[1] > sb[2]) if higher_is_better else (sa[2] < sb[1])
    worse = (sa[2] < sb[1]) if higher_is_better else (sa[1] > sb[2])
    return ('holds' if better else 'does not hold' if worse else 'inconclusive'), text


def report_header(title, command, elapsed, computed, n_cells):
    """The first lines of a report.md: its title, what generated it and when, how many
    cells were computed now; ends with a blank line."""
    L = ['# %s' % title, '']
    L.append('Generated %s by `%s`%s.' % (
        datetime.datetime.now().strftime('%Y-%m-%d %H:%M'), command or 'uhlm-experiments',
        '' if elapsed is None else ' in %.0f s' % elapsed))
    if computed is not None:
        L.append('%d of %d cells computed in this invocation (the rest were stored).'
                 % (computed, n_cells))
    L.append('')
    return L


def write_report(out_dir, config, records, command='', elapsed=None, computed=None):
    """Write tables, plots and report.md into ``out_dir``; return the report path."""
    conditions, worlds = list(config.conditions), [world_label(w) for w in config.worlds]
    WORLD_FILES.update({world_label(w): w for w in config.worlds})
    groups = world_groups(worlds)
    rows = episode_rows(records)
    columns = episode_columns(rows)
    _write_csv(os.path.join(out_dir, 'episodes.csv'), columns,
               [[r.get(k, '') if k == 'robot' else r.get(k) for k in columns] for r in rows])
    means = run_means(rows, 'learn')
    _write_csv(os.path.join(out_dir, 'runs.csv'),
               ('condition', 'world', 'seed') + METRICS,
               [list(k) + [v[m] for m in METRICS] for k, v in sorted(means.items())])
    per_world = summarise(means, conditions, {w: (w,) for w in worlds})
    per_group = summarise(means, conditions, groups)
    table = []
    for (c, g), stats in sorted(list(per_group.items()) + list(per_world.items())):
        for m in METRICS:
            mean, low, high, n = stats[m]
            table.append([c, g, m, mean, low, high, n])
    _write_csv(os.path.join(out_dir, 'summary.csv'),
               ('condition', 'worlds', 'metric', 'mean', 'ci95_low', 'ci95_high', 'n_runs'),
               table)
    curves = learning_curves(rows, conditions, worlds)
    _write_csv(os.path.join(out_dir, 'learning_curves.csv'),
               ('condition', 'world', 'episode', 'success_rate', 'wilson_low', 'wilson_high',
                'n_runs'),
               [[c, w] + list(p) for (c, w), pts in sorted(curves.items()) for p in pts])
    eff = sample_efficiency(rows, conditions, worlds)
    _write_csv(os.path.join(out_dir, 'sample_efficiency.csv'),
               ('condition', 'world', 'seed', 'episodes_to_90pct_over_10'),
               [[c, w, '%s/%s' % s if isinstance(s, tuple) else s,    # seed/robot
                 'not reached' if v is None else v]
                for (c, w), d in sorted(eff.items()) for s, v in d['per_seed'].items()])
    rep = repeat_summary(records, conditions, worlds)
    rep_keys = ('learn_success', 'frozen_success', 'unfrozen_success', 'clusters_learn',
                'clusters_learn_first', 'clusters_learn_last', 'clusters_needed_frozen',
                'clusters_new_unfrozen')
    _write_csv(os.path.join(out_dir, 'repeat.csv'),
               ('condition', 'world') + tuple(k + s for k in rep_keys
                                              for s in ('', '_low', '_high'))
               + ('runs_without_new_cluster', 'n_runs'),
               [[c, w] + [v for k in rep_keys for v in d[k][:3]]
                + [d['no_new_cluster'], d['n']] for (c, w), d in sorted(rep.items())])
    grid = [c for c in GRID_CONDITIONS if c in conditions] or conditions[:4]
    files = write_plots(out_dir, records, per_group, curves, conditions, worlds, groups, grid)

    L = report_header('UHLM experiments report', command, elapsed, computed, len(records))
    L.append('- code fingerprint (sweep.CODE_MODULES): `%s`' % config.code)
    L.append('- conditions: %s' % ', '.join(conditions))
    L.append('- worlds: %s; held out of all tuning: %s' % (
        ', '.join(worlds), ', '.join(groups.get('held-out', ())) or 'none in this sweep'))
    L.append('- %d seeds x %d learning episodes per condition and world (learning carried '
             'across a seed\'s episodes), then %d episodes from new start positions frozen and '
             '%d unfrozen' % (config.seeds, config.episodes, config.repeat, config.repeat))
    L.append('- intervals: 95% Student-t over runs (one run = one seed of one world, its '
             'episodes averaged first), clipped to the metric\'s range (rates to [0, 1], counts '
             'to >= 0); learning curves use Wilson intervals over runs')
    L.append('')
    L.append('## Headline (learning episodes)')
    L.append('')
    head_groups = [g for g in ('tuning', 'held-out') if g in groups]
    cols = ['success (%s)' % g for g in head_groups] + [
        'steps', 'path/straight (successes)', 'turns per m', 'collision steps',
        'clusters per episode']
    L.append('| condition | ' + ' | '.join(cols) + ' |')
    L.append('|---|' + '---|' * len(cols))
    for c in conditions:
        cells = [_cell(per_group[(c, g)]['success'], 'success') for g in head_groups]
        cells += [_cell(per_group[(c, 'all')][m], m) for m in
                  ('steps', 'path_ratio', 'turns_per_m', 'collisions', 'clusters_created')]
        L.append('| %s | %s |' % (c, ' | '.join(cells)))
    L.append('')
    L.append('Condition labels: ' + '; '.join('`%s` %s' % (c, CONDITIONS[c].label)
                                              for c in conditions) + '.')
    L.append('')
    claims = _claims(per_group, rep, conditions, groups)
    if claims:
        L.append('## Claims of the paper, checked on these runs')
        L.append('')
        L.extend(claims)
    pairs = [(c, 'mlp_1') for c in conditions if c != 'mlp_1' and 'mlp_1' in conditions
             and CONDITIONS[c].rules == CONDITIONS['mlp_1'].rules
             and CONDITIONS[c].learner not in ('rules', 'random', 'qlearning')
             and CONDITIONS[c].params.get('epsilon', 0.0) == 0.0]
    if pairs:
        L.append('')
        L.append('## Does learning change what the robot does?')
        L.append('')
        L.append('Learning episodes identical (outcome, steps, path length) to those of the '
                 'same seed\'s MLP with the same initial weights that learns nothing '
                 '(`mlp_1`: EBP toward its own output is a no-op). Conditions with '
                 'exploration are left out (their random draws differ anyway).')
        L.append('')
        L.append('| condition | reference | identical episodes |')
        L.append('|---|---|---|')
        for c, ref in pairs:
            same, n = identical_episodes(rows, c, ref)
            L.append('| %s | %s | %d / %d |' % (c, ref, same, n))
    L.append('')
    L.append('## Per world (learning episodes)')
    for m in ('success', 'path_ratio', 'turns_per_m', 'steps', 'wall_time'):
        L.append('')
        L.append('### %s' % METRIC_LABELS[m])
        L.append('')
        L.append('| condition | ' + ' | '.join(worlds) + ' |')
        L.append('|---|' + '---|' * len(worlds))
        for c in conditions:
            cells = ' | '.join(_cell(per_world[(c, w)][m], m) for w in worlds)
            L.append('| %s | %s |' % (c, cells))
    L.append('')
    L.append('## Sample efficiency')
    L.append('')
    L.append('Episodes until the success rate over a 10-episode window first reaches 90%: '
             'median over seeds (reached / runs). "not reached" = censored: more than half of '
             'the seeds never met the criterion within the learning episodes (their count is '
             'only known to exceed it); with fewer than 10 learning episodes it cannot be met.')
    L.append('')
    L.append('| condition | ' + ' | '.join(worlds) + ' |')
    L.append('|---|' + '---|' * len(worlds))
    for c in conditions:
        cells = []
        for w in worlds:
            d = eff[(c, w)]
            med = 'not reached' if d['median'] is None else '%g' % d['median']
            cells.append('%s (%d/%d)' % (med, d['reached'], d['n']))
        L.append('| %s | %s |' % (c, ' | '.join(cells)))
    if rep:
        L.append('')
        L.append('## Repeat from new start positions')
        L.append('')
        L.append('New start positions: the world\'s start jitter drawn with another seed. '
                 '"needed (frozen)": judged steps of the frozen run whose output no cluster '
                 'recognised (distance > r) with a non-zero award, i.e. steps that would have '
                 'created a cluster. "new (unfrozen)": clusters created when learning goes on. '
                 'Cluster counts are per run (summed over its episodes).')
        L.append('')
        L.append('| condition | world | success learn | success frozen | success unfrozen | '
                 'clusters learned (all / first %d / last %d episodes) | needed (frozen) | '
                 'new (unfrozen) | runs with no new |' % (config.repeat, config.repeat))
        L.append('|---|---|---|---|---|---|---|---|---|')
        for c in conditions:
            for w in worlds:
                d = rep.get((c, w))
                if d is None or (CONDITIONS[c].learner in ('rules', 'random')):
                    continue
                L.append('| %s | %s | %s | %s | %s | %s / %s / %s | %s | %s | %d/%d |' % (
                    c, w, _cell(d['learn_success'], 'success'),
                    _cell(d['frozen_success'], 'success'),
                    _cell(d['unfrozen_success'], 'success'),
                    _cell(d['clusters_learn'], 'clusters_created'),
                    _cell(d['clusters_learn_first'], 'clusters_created'),
                    _cell(d['clusters_learn_last'], 'clusters_created'),
                    _cell(d['clusters_needed_frozen'], 'clusters_created'),
                    _cell(d['clusters_new_unfrozen'], 'clusters_created'),
                    d['no_new_cluster'], d['n']))
    L.extend(paired_section(means, conditions, worlds, study_of(conditions)))
    L.append('')
    L.append('## Files')
    L.append('')
    L.append('- tables: `episodes.csv` (every episode of every phase), `runs.csv` (per-run '
             'means), `summary.csv` (means and intervals per world and world group), '
             '`learning_curves.csv`, `sample_efficiency.csv`, `repeat.csv`; `cells/` holds one '
             'JSON per finished cell (delete one to recompute it)')
    for key, name in files.items():
        L.append('- %s: ![%s](%s)' % (key, key, name))
    L.append('')
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w') as f:
        f.write('\n'.join(L))
    return path


def paired_section(means, conditions, worlds, pairs):
    """Markdown lines: paired comparisons a - b per world (t interval, Wilcoxon p)."""
    rows = []
    for a, b, metric, hib in pairs:
        if a not in conditions or b not in conditions:
            continue
        for w, r in paired_table(means, a, b, metric, worlds).items():
            better = (r['verdict'] == 'a>b') == hib and r['verdict'] != 'no difference'
            verdict = ('%s better' % a if better else
                       'no difference' if r['verdict'] == 'no difference' else '%s better' % b)
            rows.append('| %s | %s | %s | %s | %s | %d | %.3g | %s |' % (
                a, b, metric, w, fmt_ci(r['mean'], r['low'], r['high'], DIGITS[metric]),
                r['n'], r['wilcoxon_p'], verdict))
    if not rows:
        return []
    return ['', '## Paired comparisons over shared seeds', '',
            'Per world, the per-seed differences a - b of the run means (the same seeds, so '
            'the same start jitter): their mean with the paired Student-t 95% interval, and '
            'the two-sided Wilcoxon signed-rank p (exact). The verdict uses the t interval '
            '(excluding 0 or not).', '',
            '| a | b | metric | world | mean a - b [95%] | seeds | Wilcoxon p | verdict |',
            '|---|---|---|---|---|---|---|---|'] + rows


def _claims(summary, rep, conditions, groups):
    out = []
    gs = [g for g in ('tuning', 'held-out') if g in groups] or ['all']

    def line(claim, pairs):
        pairs = [p for p in pairs if p[0] in conditions and p[1] in conditions]
        if pairs:
            out.append('- **%s**' % claim)
        for a, b, m, hib in pairs:
            for g in gs:
                verdict, text = compare(summary, a, b, m, g, hib)
                out.append('  - %s, %s worlds: %s (%s)' % (m, g, verdict, text))

    line('MLP-ART-RL is better than a plain MLP at 1 or 5 EBP iterations (more successes, '
         'less chaotic: fewer turns per metre)',
         [('mlp_art_rl_1', 'mlp_1', 'success', True),
          ('mlp_art_rl_1', 'mlp_1', 'turns_per_m', False),
          ('mlp_art_rl_5', 'mlp_5', 'success', True),
          ('mlp_art_rl_5', 'mlp_5', 'turns_per_m', False)])
    line('At 50 iterations the plain MLP catches up (success not below MLP-ART-RL) but '
         'trains slower (more wall time per episode)',
         [('mlp_art_rl_1', 'mlp_50', 'success', True),
          ('mlp_art_rl_1', 'mlp_50', 'wall_time', False)])
    line('MLP-ART-RL learns at all: better than the random floor and than no learning (rules)',
         [('mlp_art_rl_1', 'random_simple', 'success', True),
          ('mlp_art_rl_1', 'rules_simple', 'success', True)])
    line('Versus classical RL (tabular Q-learning on a discretised state)',
         [('mlp_art_rl_1', 'qlearning_simple', 'success', True)])
    for c in ('mlp_art_rl_1', 'mlp_art_rl_5'):
        ds = [d for (cc, _), d in rep.items() if cc == c]
        if not ds:
            continue
        none = sum(d['no_new_cluster'] for d in ds)
        n = sum(d['n'] for d in ds)
        first = sum(d['clusters_learn_first'][0] * d['n'] for d in ds)
        last = sum(d['clusters_learn_last'][0] * d['n'] for d in ds)
        new = sum(d['clusters_new_unfrozen'][0] * d['n'] for d in ds)
        out.append('- **After one learning run the clusters already created are usually '
                   'enough from new start positions** (%s): %d of %d runs created no new '
                   'cluster in the unfrozen repeat (%s); clusters created in the repeat: '
                   '%d in total, against %d in the first and %d in the last learning '
                   'episodes of the same number (from the old start positions)' % (
                       c, none, n, 'holds' if n and none > n / 2 else 'does not hold',
                       round(new), round(first), round(last)))
    if not out:
        return out
    out.append('')
    out.append('"holds"/"does not hold" require the two 95% intervals to be disjoint; '
               'otherwise "inconclusive". These verdicts are computed from the runs above, '
               'nothing is hand-entered; they judge the measured task, not the paper\'s MRS '
               'simulator.')
    return out
