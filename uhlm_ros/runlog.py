"""A run's record and its folder: per-step and per-episode CSV, summary.json and the plots.

The ROS graph (:mod:`uhlm_ros.graph`) and the headless runner
(:mod:`uhlm_ros.experiments.headless`) feed the same :class:`RunRecorder` with the same records
(:mod:`uhlm_ros.records`), so both write identical folders:

* ``steps.csv``: one row per observation: episode, step, time (sim s), x, y, yaw, mode, action,
  linear, angular, award (of this step's command, from the critic; empty if none came),
  clusters and vigilance r (before the step's learning), created (a cluster was created for
  this step), cluster_award, branch (of the learning procedure);
* ``episodes.csv``: episode, outcome, success, steps, sim_time, path_length, straight_line
  (start to goal, m), path_ratio, collisions, turns, turns_per_m, clusters_created,
  clusters_total, awards_pos, awards_neg, wall_time;
* ``summary.json`` (with ``award_components``: each award component summed over the run, and
  ``award_parameters``: the critic's parameters, the setting of every component);
  ``trajectories.png`` (Figs. 3 and 4: paths over the world, cluster creation
  points marked by award); ``learning_curve.png``.
"""
import csv
from dataclasses import asdict, dataclass, fields
import json
import math
import os

from uhlm_ros.navigation.wire import record_float

STEP_FIELDS = ('episode', 'step', 'time', 'x', 'y', 'yaw', 'mode', 'action', 'linear',
               'angular', 'award', 'clusters', 'vigilance', 'created', 'cluster_award', 'branch')
TURN_ACTIONS = (1, 2, 3)


@dataclass
class EpisodeRow:
    """Per-episode metrics (see the module docstring)."""

    episode: int
    outcome: str
    success: bool
    steps: int
    sim_time: float
    path_length: float
    straight_line: float
    path_ratio: float
    collisions: int
    turns: int
    turns_per_m: float
    clusters_created: int
    clusters_total: int
    awards_pos: int
    awards_neg: int
    wall_time: float


EPISODE_FIELDS = tuple(f.name for f in fields(EpisodeRow))


class RunRecorder:
    """Collects decisions, awards, learning steps and episode ends keyed by observation stamp."""

    def __init__(self):
        self.steps = {}            # key -> row dict
        self.episodes = []         # EpisodeRow
        self.markers = []          # (x, y, award) where clusters were created
        self._starts = {}          # episode -> (x, y)
        self.award_components = {}  # component -> sum over the run's awards
        self.award_parameters = {}  # the critic's parameters (every component's setting)
        # The map memory the run ended with (a model of the world, not a record: the headless
        # runner sets it, for its caller to hand to a next run; not written to the folder).
        self.memory = None

    def decision(self, key, episode, step, time, pose, mode, action, linear, angular,
                 clusters, vigilance):
        """One observation and the command answering it."""
        row = self.steps.setdefault(key, dict.fromkeys(STEP_FIELDS, ''))
        row.update(episode=episode, step=step, time=time, x=pose[0], y=pose[1], yaw=pose[2],
                   mode=mode, action=action, linear=linear, angular=angular, clusters=clusters,
                   vigilance=vigilance)
        self._starts.setdefault(episode, (pose[0], pose[1]))

    def add_decision(self, d, episode, step):
        """A :class:`uhlm_ros.records.Decision` as the row of ``episode``'s ``step``."""
        self.decision(d.key, episode, step, d.key * 1e-9, d.pose, d.mode, d.action, d.linear,
                      d.angular, d.clusters, d.vigilance)

    def add_award(self, a):
        """A :class:`uhlm_ros.records.Award` (or anything with ``key`` and ``value``)."""
        self.award(a.key, a.value)

    def add_learned(self, learned):
        """A :class:`uhlm_ros.records.Learned`."""
        self.learned(learned.key, learned.x, learned.y, learned.created, learned.cluster_award,
                     learned.branch)

    def award(self, key, value, components=None):
        """The critic's award of step ``key`` (the total) and, if given, its components."""
        value = float(value)
        self.steps.setdefault(key, dict.fromkeys(STEP_FIELDS, ''))['award'] = \
            int(value) if value.is_integer() else value
        self.add_components(components)

    def add_components(self, components):
        """Add one award's components (a dict) to the run's sums."""
        for name, v in (components or {}).items():
            self.award_components[name] = self.award_components.get(name, 0.0) + float(v)

    def learned(self, key, x, y, created, cluster_award, branch):
        """The learning step run for step ``key``."""
        row = self.steps.setdefault(key, dict.fromkeys(STEP_FIELDS, ''))
        row.update(created=bool(created), cluster_award=int(cluster_award), branch=branch)
        if created:
            self.markers.append((float(x), float(y), int(cluster_award)))

    def episode_end(self, episode, outcome, steps, sim_time, path_length, collisions, goal,
                    wall_time=math.nan, clusters_total=0):
        """Close an episode with the sim's figures; metrics come from its step rows."""
        rows = self.episode_rows(episode)
        start = self._starts.get(episode, (math.nan, math.nan))
        straight = math.hypot(goal[0] - start[0], goal[1] - start[1])
        turns = sum(1 for r in rows if r['action'] in TURN_ACTIONS)
        awards = [r['award'] for r in rows if r['award'] != '']
        self.episodes.append(EpisodeRow(
            episode=int(episode), outcome=outcome, success=outcome == 'goal', steps=int(steps),
            sim_time=float(sim_time), path_length=float(path_length), straight_line=straight,
            path_ratio=float(path_length) / straight if straight > 0 else math.nan,
            collisions=int(collisions), turns=turns,
            turns_per_m=turns / path_length if path_length > 0 else math.nan,
            clusters_created=sum(1 for r in rows if r['created'] is True),
            clusters_total=int(clusters_total), awards_pos=sum(1 for a in awards if a > 0),
            awards_neg=sum(1 for a in awards if a < 0), wall_time=float(wall_time)))

    def episode_rows(self, episode):
        """Step rows of one episode in time order."""
        rows = [r for r in self.steps.values() if r['episode'] == episode]
        return sorted(rows, key=lambda r: r['time'])

    def trajectories(self):
        """One [(x, y), ...] list per finished episode."""
        return [[(r['x'], r['y']) for r in self.episode_rows(e.episode)] for e in self.episodes]

    def summary(self, **extra):
        """Headline figures of the run plus ``extra``."""
        eps = self.episodes
        n = len(eps)
        ok = [e for e in eps if e.success]
        return dict(
            episodes=n, successes=len(ok), success_rate=len(ok) / n if n else math.nan,
            mean_steps=sum(e.steps for e in eps) / n if n else math.nan,
            mean_path_ratio_success=(sum(e.path_ratio for e in ok) / len(ok)) if ok else math.nan,
            collisions=sum(e.collisions for e in eps),
            clusters_created=sum(e.clusters_created for e in eps),
            clusters_total=eps[-1].clusters_total if eps else 0,
            outcomes=[e.outcome for e in eps],
            award_components=dict(self.award_components),
            award_parameters=dict(self.award_parameters), **extra)

    def write(self, out_dir, spec=None, summary=None, plots=True):
        """Write the CSVs, summary.json and (with ``spec``) the plots into ``out_dir``."""
        os.makedirs(out_dir, exist_ok=True)
        rows = sorted((r for r in self.steps.values() if r['episode'] != ''),
                      key=lambda r: r['time'])
        _write_csv(os.path.join(out_dir, 'steps.csv'), STEP_FIELDS, rows)
        _write_csv(os.path.join(out_dir, 'episodes.csv'), EPISODE_FIELDS,
                   [asdict(e) for e in self.episodes])
        summary = summary if summary is not None else self.summary()
        with open(os.path.join(out_dir, 'summary.json'), 'w') as f:
            json.dump(jsonable(summary), f, indent=2, sort_keys=True)
        if plots and spec is not None:
            plot_run(self, spec, out_dir)
        return summary


def plot_run(recorder, spec, out_dir, title=None):
    """trajectories.png and learning_curve.png of a recorded run."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from sim_node.plotting import plot_trajectories
    # An episode whose step records never arrived (a monitor that joined late, a lost record)
    # has no trajectory to draw; it still counts in the title and the learning curve.
    drawn = [t for t in recorder.trajectories() if t]
    plot_trajectories(spec, drawn, os.path.join(out_dir, 'trajectories.png'),
                      markers=recorder.markers,
                      title=title or '%s: %d episodes%s' % (
                          spec.name, len(recorder.episodes),
                          '' if len(drawn) == len(recorder.episodes) else
                          ' (%d without step records)' % (len(recorder.episodes) - len(drawn))))
    eps = recorder.episodes
    fig, ax = plt.subplots(figsize=(7, 4))
    if eps:
        x = [e.episode + 1 for e in eps]
        ax.plot(x, [e.steps for e in eps], 'o-', label='steps')
        for e in eps:
            if not e.success:
                ax.plot(e.episode + 1, e.steps, 'rx', markersize=10)
        ax2 = ax.twinx()
        ax2.step(x, [e.clusters_total for e in eps], where='post', color='tab:orange',
                 label='clusters')
        ax2.set_ylabel('clusters (ART-2)')
        ax2.legend(loc='upper right')
    ax.set_xlabel('episode (x: not reached)')
    ax.set_ylabel('steps to the end of the episode')
    ax.set_title('learning curve')
    ax.legend(loc='upper left')
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'learning_curve.png'), dpi=100)
    plt.close(fig)


def plot_fleet(recorders, spec, path, title=None):
    """One trajectories PNG of a run of several robots at ``path``: every robot's start, goal
    and episodes in its colour, a legend by robot name (sim_node.plotting.plot_trajectories
    with ``robots``). ``recorders``: {robot name: RunRecorder}, or (name, recorder[, ...])
    tuples such as headless.run_fleet returns. Returns path."""
    from sim_node.plotting import plot_trajectories
    from sim_node.worldfile import load_world, WorldSpec
    if not isinstance(spec, WorldSpec):
        spec = load_world(spec)
    pairs = recorders.items() if isinstance(recorders, dict) else \
        [(entry[0], entry[1]) for entry in recorders]
    trajectories, robots, markers, episodes = [], [], [], 0
    for name, recorder in pairs:
        for t in recorder.trajectories():
            if t:
                trajectories.append(t)
                robots.append(name)
        markers += recorder.markers
        episodes = max(episodes, len(recorder.episodes))
    return plot_trajectories(spec, trajectories, path, markers=markers, robots=robots,
                             title=title or '%s: %d robots, %d episodes'
                             % (spec.name, len(spec.robots), episodes))


def _write_csv(path, names, rows):
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=names, extrasaction='ignore')
        writer.writeheader()
        for row in rows:      # a non-finite float as an empty cell, never 'nan'
            writer.writerow({k: record_float(v) if isinstance(v, float) else v
                             for k, v in row.items()})


def jsonable(value):
    """JSON-safe copy: non-finite floats become None, tuples lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value
