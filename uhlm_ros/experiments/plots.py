"""PNG plots of a sweep: learning curves, metric bars with intervals, trajectory grids."""
import math
import os

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
import numpy as np

from sim_node.plotting import AWARD_COLOURS, draw_world, plot_trajectories, robot_colours
from sim_node.worldfile import load_world
from uhlm_ros.experiments.aggregate import METRIC_LABELS

BAR_METRICS = ('success', 'steps', 'path_ratio', 'turns_per_m', 'collisions',
               'clusters_created')


def _figure(w, h):
    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def _colours(conditions):
    from matplotlib import colormaps
    cmap = colormaps['tab20']
    return {c: cmap(i % 20) for i, c in enumerate(conditions)}


def plot_learning_curves(curves, conditions, worlds, path):
    """Success rate vs learning episode, one panel per world, one line per condition."""
    n = len(worlds) + 1
    cols = min(3, n)
    rows = int(math.ceil(n / cols))
    fig = _figure(5.0 * cols, 3.6 * rows)
    colours = _colours(conditions)
    for i, w in enumerate(worlds):
        ax = fig.add_subplot(rows, cols, i + 1)
        for c in conditions:
            pts = curves.get((c, w), [])
            if not pts:
                continue
            x = [p[0] for p in pts]
            ax.plot(x, [p[1] for p in pts], ('-', '--', '-.', ':')[conditions.index(c) % 4],
                    color=colours[c], linewidth=1.3, label=c)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(w)
        ax.set_xlabel('learning episode')
        ax.set_ylabel('success rate over seeds')
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(rows, cols, len(worlds) + 1)
    ax.axis('off')
    ax.legend(handles=[Line2D([], [], color=colours[c], label=c,
                              linestyle=('-', '--', '-.', ':')[i % 4])
                       for i, c in enumerate(conditions)], loc='center', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def plot_key_curves(curves, conditions, groups, path):
    """Success vs learning episode pooled over each world group, Wilson 95% bands."""
    from uhlm_ros.experiments.stats import wilson_ci
    names = [g for g in groups if g != 'all'] or list(groups)
    fig = _figure(6.0 * len(names), 4.2)
    colours = _colours(conditions)
    styles = ('-', '--', '-.', ':')
    for k, g in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1)
        for i, c in enumerate(conditions):
            by_ep = {}
            for w in groups[g]:
                for ep, p, _, _, n in curves.get((c, w), []):
                    ok, tot = by_ep.get(ep, (0, 0))
                    by_ep[ep] = (ok + round(p * n), tot + n)
            if not by_ep:
                continue
            eps = sorted(by_ep)
            stats = [wilson_ci(*by_ep[e]) for e in eps]
            ax.plot(eps, [s[0] for s in stats], styles[i % 4], color=colours[c], label=c,
                    linewidth=1.6)
            ax.fill_between(eps, [s[1] for s in stats], [s[2] for s in stats],
                            color=colours[c], alpha=0.12)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title('%s worlds: %s' % (g, ', '.join(groups[g])), fontsize=9)
        ax.set_xlabel('learning episode')
        ax.set_ylabel('success rate (Wilson 95%)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def plot_metric_bars(summary, conditions, groups, path, metrics=BAR_METRICS):
    """Per metric: one bar per condition and world group, with 95% interval whiskers."""
    cols = 3
    rows = int(math.ceil(len(metrics) / cols))
    fig = _figure(6.0 * cols, 0.32 * len(conditions) * rows + 1.5 * rows)
    group_names = list(groups)
    h = 0.8 / max(1, len(group_names))
    gcol = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red')
    y = np.arange(len(conditions))
    for k, m in enumerate(metrics):
        ax = fig.add_subplot(rows, cols, k + 1)
        for j, g in enumerate(group_names):
            means, lo, hi = [], [], []
            for c in conditions:
                mean, low, high, _ = summary[(c, g)][m]
                means.append(0.0 if math.isnan(mean) else mean)
                lo.append(0.0 if math.isnan(low) else mean - low)
                hi.append(0.0 if math.isnan(high) else high - mean)
            ax.barh(y + (j - (len(group_names) - 1) / 2) * h, means, height=h,
                    xerr=[lo, hi], color=gcol[j % 4], alpha=0.8, capsize=2, label=g)
        ax.set_yticks(y)
        ax.set_yticklabels(conditions, fontsize=8)
        ax.invert_yaxis()
        ax.set_title(METRIC_LABELS[m], fontsize=10)
        ax.grid(axis='x', alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8, loc='lower right')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


# World label -> world file, for worlds given as paths (set by the report writer).
WORLD_FILES = {}


def _spec(world):
    return load_world(WORLD_FILES.get(world, world))


def _draw_paths(ax, trajectories, markers, robots=None, spec=None):
    """Paths coloured by their order, or by robot (``robots``: the robot of each path, in a
    world ``spec`` of several robots)."""
    from matplotlib import colormaps
    cmap = colormaps['viridis']
    n = len(trajectories)
    by_robot = robot_colours(spec) if robots and spec is not None else {}
    for i, t in enumerate(trajectories):
        xy = np.asarray(t, dtype=float)
        if xy.ndim != 2 or len(xy) == 0:
            continue
        colour = by_robot[robots[i]] if by_robot else cmap(0.1 + 0.75 * i / max(1, n - 1))
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=0.9, zorder=5)
        ax.plot(xy[-1, 0], xy[-1, 1], marker='x', color=colour, markersize=4, zorder=6)
    for x, y, a in markers or []:
        ax.scatter([x], [y], s=40, color=AWARD_COLOURS.get(int(np.sign(a)), 'gold'),
                   edgecolors='black', linewidths=0.6, zorder=7)


def plot_trajectory_grid(records, conditions, worlds, path, seed=0, phase='learn'):
    """Rows: conditions; columns: worlds; the seed's paths and cluster-creation points."""
    by = {(r['condition'], r['world']): r for r in records if r['seed'] == seed}
    fig = _figure(3.2 * len(worlds), 3.3 * len(conditions))
    for i, c in enumerate(conditions):
        for j, w in enumerate(worlds):
            ax = fig.add_subplot(len(conditions), len(worlds), i * len(worlds) + j + 1)
            draw_world(ax, _spec(w))
            r = by.get((c, w))
            if r is not None:
                data = r['phases'].get(phase, {})
                _draw_paths(ax, data.get('trajectories', []), data.get('markers', []),
                            data.get('trajectory_robots'), _spec(w))
                eps = data.get('episodes', [])
                ok = sum(1 for e in eps if e['success'])
                ax.set_title('%s / %s: %d/%d' % (c, w, ok, len(eps)), fontsize=8)
            ax.set_xlabel('')
            ax.set_ylabel('')
            ax.tick_params(labelsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    return path


def plot_paper_figure(record, path, phase='learn'):
    """One world with one run's paths and cluster-creation points (like Figs. 3 and 4)."""
    data = record['phases'][phase]
    eps = data['episodes']
    ok = sum(1 for e in eps if e['success'])
    title = '%s, %s, seed %d, %s: %d/%d reached, %d clusters created' % (
        record['condition'], record['world'], record['seed'], phase, ok, len(eps),
        len(data.get('markers', [])))
    paths = data.get('trajectories', [])
    robots = data.get('trajectory_robots')     # a world of several robots: each path's robot
    keep = [i for i, t in enumerate(paths) if t]
    return plot_trajectories(_spec(record['world']), [paths[i] for i in keep], path,
                             markers=[tuple(m) for m in data.get('markers', [])], title=title,
                             robots=None if robots is None else [robots[i] for i in keep])


def write_plots(out_dir, records, rows_summary, curves, conditions, worlds, groups,
                grid_conditions):
    """Every plot of the report; returns {name: file name}."""
    files = {}
    files['learning_curves'] = os.path.basename(plot_learning_curves(
        curves, conditions, worlds, os.path.join(out_dir, 'learning_curves.png')))
    key = [c for c in grid_conditions if c in conditions]
    files['learning_curves_key'] = os.path.basename(plot_key_curves(
        curves, key, groups, os.path.join(out_dir, 'learning_curves_key.png')))
    files['metric_bars'] = os.path.basename(plot_metric_bars(
        rows_summary, conditions, groups, os.path.join(out_dir, 'metric_bars.png')))
    files['trajectories_grid'] = os.path.basename(plot_trajectory_grid(
        records, grid_conditions, worlds, os.path.join(out_dir, 'trajectories_grid.png')))
    # Fig. 3/4-style paths: the first grid condition, and the rule bases, the map memory and
    # Bug2 when swept.
    paper = list(grid_conditions[:1]) + [
        c for c in ('rules_simple', 'rules_map', 'uhlm_memory', 'bug2')
        if c in conditions and c not in grid_conditions[:1]]
    for c in paper:
        for w in worlds:
            for r in records:
                if r['condition'] == c and r['world'] == w and r['seed'] == 0:
                    for phase in ('learn', 'unfrozen'):
                        if phase in r['phases'] and 'trajectories' in r['phases'][phase]:
                            name = 'paths_%s_%s_%s.png' % (c, w, phase)
                            plot_paper_figure(r, os.path.join(out_dir, name), phase)
                            files['paths_%s_%s_%s' % (c, w, phase)] = name
    return files
