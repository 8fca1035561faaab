"""What a cell is and computes: one seed of one condition in one world, stored as one JSON file.

A cell runs three phases with the same code as the nodes (:mod:`.headless`):

1. ``learn``: ``episodes`` episodes with learning carried across them (world seed = seed);
   with a step ``budget`` instead, episodes until they have taken that many environment steps
   (control periods, counted the same way for every learner; the last episode runs to its
   end);
2. ``frozen``: ``repeat`` episodes from new start positions (world seed = seed +
   ``REPEAT_SEED_OFFSET``, a different draw of the world's start jitter) with the learned state
   frozen (greedy, no learning); for a learner with ART-2 clusters each judged step whose output
   no cluster recognises (distance > r) with a non-zero award is counted as a cluster the frozen
   model *would* have needed (``clusters_needed``);
3. ``unfrozen``: the same new start positions again, learning on, counting new clusters;
4. ``held_out`` (a sweep with ``held_out`` worlds): ``repeat`` episodes frozen in each of
   them, from the frozen phase's seed; each row names its world (``eval_world``).

A stored cell is reused only while its signature (the sweep's settings, the condition's
parameters and the code fingerprint) matches.

Several robots (a world with a ``robots:`` list): every phase runs the world's robots together
(:func:`.headless.run_fleet`), each robot with its own learner and map memory carried from
phase to phase, and writes one episode row per robot and episode, robot by robot in the world
file's order, each with the robot's name in ``robot``; the phase's ``trajectories`` come with
``trajectory_robots`` (the robot of each). A one-robot world's record is what it always was
(no ``robot`` key). ``clusters_needed`` and ``clusters_after_learning`` are summed over the
robots. A cell of several robots is one run (its robots' episodes are pooled in the run's
means); the deep-RL baselines (one-robot Gymnasium environment) and held-out worlds with
another number of robots than the swept world are refused by SweepConfig.
"""
from dataclasses import asdict, dataclass
import json
import os
import time

from sim_node.world import list_worlds, load_world
from uhlm_ros.experiments.headless import (build_learner, FrozenLearner, run_fleet,
                                           RunConfig)
from uhlm_ros.experiments.registry import CONDITIONS, DEFAULT_STUDY, GYM_LEARNERS, STUDIES
from uhlm_ros.params import check_values, CRITIC_PARAMS
from uhlm_ros.runlog import jsonable

SCHEMA = 2
# What a cell's result depends on: their hash is part of a cell's signature, so a stored cell
# is recomputed after any change to them (test_experiments_sweep checks that every module a
# headless run loads is here). The navigation, models and learners packages count whole.
CODE_MODULES = ('sim_node.world', 'sim_node.worldfile', 'sim_node.geometry', 'sim_node.params',
                'sim_node.timing', 'uhlm_ros.experiments.headless',
                'uhlm_ros.experiments.cells', 'uhlm_ros.experiments.registry',
                'uhlm_ros.experiments.deep_rl',
                'uhlm_ros.navigation', 'uhlm_ros.params',
                'uhlm_ros.models', 'uhlm_ros.learners', 'uhlm_ros.records', 'uhlm_ros.runlog',
                'sim_node.records')
REPEAT_SEED_OFFSET = 10000


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep runs; ``signature`` must match for a stored cell to be reused."""

    conditions: tuple = STUDIES[DEFAULT_STUDY].conditions
    worlds: tuple = STUDIES[DEFAULT_STUDY].worlds
    seeds: int = 10
    episodes: int = 20
    repeat: int = 5
    budget: int = 0            # > 0: the learning phase is this many environment steps
    held_out: tuple = ()       # worlds each learned cell is measured on, frozen
    code: str = ''             # fingerprint of the code (filled in by the main process)

    def __post_init__(self):
        if not self.code:
            object.__setattr__(self, 'code', code_fingerprint())
        unknown = [c for c in self.conditions if c not in CONDITIONS]
        if unknown:
            raise ValueError('unknown condition(s) %s; known: %s'
                             % (', '.join(unknown), ', '.join(CONDITIONS)))
        if not self.worlds:
            raise ValueError('a sweep needs at least one world')
        shipped = list_worlds()
        for w in self.worlds:
            if w in shipped:
                continue
            if not (w.endswith('.yaml') or os.sep in w) or not os.path.isfile(w):
                raise ValueError('unknown world %s: neither a shipped world (%s) nor a world '
                                 'file' % (w, ', '.join(shipped)))
            load_world(w)        # WorldError (a ValueError) names the file and the field
        self._check_robots()
        labels = [world_label(w) for w in self.worlds]
        if len(set(labels)) != len(labels):
            raise ValueError('two worlds share the name %s' % ', '.join(
                sorted({x for x in labels if labels.count(x) > 1})))
        if self.seeds < 1 or self.episodes < 1 or self.repeat < 0 or self.budget < 0:
            raise ValueError('need seeds >= 1, episodes >= 1, repeat >= 0, budget >= 0')

    def _check_robots(self):
        """Worlds of several robots: no deep-RL baseline (a one-robot Gymnasium environment),
        and held-out worlds with the same number of robots (each robot's learner is measured
        on the robot of its index)."""
        counts = {w: len(load_world(w).robots) for w in tuple(self.worlds) + tuple(self.held_out)}
        fleets = [w for w in self.worlds if counts[w] > 1]
        if not fleets:
            return
        gym = [c for c in self.conditions if CONDITIONS[c].learner in GYM_LEARNERS]
        if gym:
            raise ValueError('world %s has several robots: the deep-RL condition(s) %s run one '
                             'robot only' % (fleets[0], ', '.join(gym)))
        for w in self.worlds:
            for other in self.held_out:
                if counts[other] != counts[w]:
                    raise ValueError('held-out world %s has %d robot(s), world %s %d: a '
                                     'held-out world needs as many robots as each swept world'
                                     % (other, counts[other], w, counts[w]))

    def controller(self, condition):
        """The controller overrides of ``condition`` (its rule base included)."""
        return CONDITIONS[condition].controller()

    def cells(self):
        return [(c, w, s) for c in self.conditions for w in self.worlds
                for s in range(self.seeds)]

    def signature(self, condition, world=None):
        cond = CONDITIONS[condition]
        sig = dict(schema=SCHEMA, episodes=self.episodes, repeat=self.repeat,
                   learner=cond.learner, controller=self.controller(condition), code=self.code)
        if self.budget:
            sig['budget'] = self.budget
        if self.held_out:
            sig['held_out'] = list(self.held_out)
        if cond.critic:
            sig['critic'] = cond.critic
        if world is not None and world not in list_worlds():
            sig['world_file'] = _file_hash(world)   # a world file: its content, not its name
        return sig


def world_label(world):
    """The name a world goes by in cell files and tables: shipped name or file stem."""
    if world in list_worlds():
        return world
    return os.path.splitext(os.path.basename(world))[0]


def _file_hash(path):
    import hashlib
    with open(path, 'rb') as f:
        return hashlib.sha1(f.read()).hexdigest()[:12]


_FINGERPRINT = []


def fingerprint_paths():
    """The files :func:`code_fingerprint` hashes: each module of :data:`CODE_MODULES` (a
    package: every .py file in its folder) and the shipped world files."""
    import importlib
    paths = []
    for name in CODE_MODULES:
        mod = importlib.import_module(name)
        if os.path.basename(mod.__file__) == '__init__.py':
            folder = os.path.dirname(mod.__file__)
            paths += sorted(os.path.join(folder, f) for f in os.listdir(folder)
                            if f.endswith('.py'))
        else:
            paths.append(mod.__file__)
    from sim_node.worldfile import WORLDS_DIR
    paths += sorted(os.path.join(WORLDS_DIR, f) for f in os.listdir(WORLDS_DIR)
                    if f.endswith('.yaml'))
    return paths


def code_fingerprint():
    """Short SHA-1 over the source of :data:`CODE_MODULES` and the shipped worlds."""
    if not _FINGERPRINT:
        import hashlib
        h = hashlib.sha1()
        for path in fingerprint_paths():
            with open(path, 'rb') as f:
                h.update(f.read())
        _FINGERPRINT.append(h.hexdigest()[:12])
    return _FINGERPRINT[0]


def cell_path(out_dir, condition, world, seed):
    return os.path.join(out_dir, 'cells', '%s__%s__%03d.json' % (condition, world_label(world),
                                                                 seed))


class _ProbeFrozen(FrozenLearner):
    """Frozen learner that counts judged steps no ART-2 cluster would recognise."""

    learns = True      # the agent keeps records, so every judged step reaches learn()

    def __init__(self, learner):
        super().__init__(learner)
        self.needed = 0

    def learn(self, x, award, y=None):
        if self.inner.needs_new_cluster(x, award, y):
            self.needed += 1
        return None


def _rows(fleet, phase, trajectories):
    """A phase's record from run_fleet's (name, recorder, learner) triples: the episode rows
    (with ``robot`` where the world has several), trajectories, markers and award sums."""
    named = len(fleet) > 1
    rows, paths, robots, markers = [], [], [], []
    components, parameters = {}, {}
    for name, recorder, _ in fleet:
        for e in recorder.episodes:
            row = asdict(e)
            row['phase'] = phase
            if named:
                row['robot'] = name
            rows.append(row)
        if trajectories:
            for t in recorder.trajectories():
                paths.append([[round(float(x), 2), round(float(y), 2)] for x, y in t])
                robots.append(name)
            markers += [[round(x, 2), round(y, 2), a] for x, y, a in recorder.markers]
        for k, v in recorder.award_components.items():    # the one robot's: as they are
            components[k] = components[k] + v if k in components else v
        parameters = dict(recorder.award_parameters)
    out = dict(episodes=rows)
    if trajectories:
        out['trajectories'] = paths
        if named:
            out['trajectory_robots'] = robots
        out['markers'] = markers
    out['award_components'] = components
    out['award_parameters'] = parameters
    return out


def learning_run(config, condition, world, seed):
    """The RunConfig of a cell's learning phase (run with ``max_steps=config.budget or
    None``; ``uhlm-experiments --bag`` replays it)."""
    cond = CONDITIONS[condition]
    # with a step budget, the episode count only bounds the loop (an episode takes >= 1 step)
    return RunConfig(world=world, episodes=config.budget or config.episodes, seed=seed,
                     learner=cond.learner, controller=config.controller(condition),
                     critic=dict(cond.critic))


def run_cell(config, condition, world, seed, trajectories=None):
    """Run one cell; return its JSON-ready record (episode rows of every phase)."""
    cond = CONDITIONS[condition]
    if cond.learner in GYM_LEARNERS:       # a deep-RL baseline through UHLMNav-v0
        return _run_gym_cell(config, cond, world, seed)
    keep = (seed == 0) if trajectories is None else trajectories
    t0 = time.perf_counter()
    run = learning_run(config, condition, world, seed)
    n = len(load_world(world).robots)
    learners = [build_learner(run)] + [None] * (n - 1)    # robot i > 0: seeded seed + i
    # run_fleet ends every episode for the learners itself (once, as the node does)
    learned = run_fleet(run, learners=learners, max_steps=config.budget or None)
    learners = [lr for _, _, lr in learned]
    memories = [rec.memory for _, rec, _ in learned]
    record = dict(condition=condition, world=world_label(world), seed=seed,
                  signature=config.signature(condition, world), phases={},
                  critic=run.critic_values())
    record['phases']['learn'] = _rows(learned, 'learn', keep)
    if config.repeat:
        new = RunConfig(world=world, episodes=config.repeat, seed=seed + REPEAT_SEED_OFFSET,
                        learner=cond.learner, controller=config.controller(condition),
                        critic=dict(cond.critic))
        # both phases start from the map memory the learning phase ended with (frozen, a run
        # adds nothing to it)
        probes = [_ProbeFrozen(lr) for lr in learners]
        explores = [lr.explore for lr in learners]
        for lr in learners:
            lr.explore = False                                  # frozen: greedy
        frozen_fleet = run_fleet(new, learners=probes, memories=memories)
        for lr, explore in zip(learners, explores):
            lr.explore = explore
        frozen = _rows(frozen_fleet, 'frozen', keep)
        frozen['clusters_needed'] = sum(probe.needed for probe in probes)
        record['phases']['frozen'] = frozen
        held = []
        for other in config.held_out:
            run = RunConfig(world=other, episodes=config.repeat,
                            seed=seed + REPEAT_SEED_OFFSET, learner=cond.learner,
                            controller=config.controller(condition), critic=dict(cond.critic))
            fleet = run_fleet(run, learners=learners, freeze=True)
            held += [dict(row, eval_world=world_label(other))
                     for row in _rows(fleet, 'held_out', False)['episodes']]
        if config.held_out:
            record['phases']['held_out'] = dict(episodes=held)
        unfrozen = run_fleet(new, learners=learners, memories=memories)
        record['phases']['unfrozen'] = _rows(unfrozen, 'unfrozen', keep)
    record['clusters_after_learning'] = int(sum(lr.n_clusters for lr in learners))
    record['wall_time'] = time.perf_counter() - t0
    return record


def _run_gym_cell(config, cond, world, seed):
    """A deep-RL condition's cell (:mod:`.deep_rl`), in the headless cell's form: no
    unfrozen phase, no clusters."""
    from uhlm_ros.experiments import deep_rl
    t0 = time.perf_counter()
    phases = deep_rl.run_phases(cond, world, seed, config.budget or config.episodes * 240,
                                config.repeat, config.held_out, seed + REPEAT_SEED_OFFSET,
                                world_label)
    return dict(condition=cond.name, world=world_label(world), seed=seed,
                signature=config.signature(cond.name, world), phases=phases,
                critic=check_values(CRITIC_PARAMS, cond.critic), clusters_after_learning=0,
                wall_time=time.perf_counter() - t0)


def load_cell(out_dir, config, condition, world, seed):
    """The stored record of a cell, or None when absent, unreadable or from another config."""
    path = cell_path(out_dir, condition, world, seed)
    try:
        with open(path) as f:
            record = json.load(f)
    except (OSError, ValueError):
        return None
    if record.get('signature') != jsonable(config.signature(condition, world)):
        return None
    return record


class SweepError(RuntimeError):
    """A sweep cannot start (no scheduler, no Dask, a worker at another code fingerprint)."""


class SweepFailed(RuntimeError):
    """Some cells failed twice; every other cell is stored and a rerun computes only these."""

    def __init__(self, failures, computed, total, out_dir):
        self.failures = failures          # [((condition, world, seed), traceback text)]
        self.computed = computed
        self.total = total
        super().__init__(
            '%d of %d cells failed (each tried twice): %s; the other cells are stored in %s, '
            'a rerun of the same command computes only the missing ones'
            % (len(failures), total, ', '.join(cell_name(*c) for c, _ in failures),
               os.path.join(out_dir, 'cells')))


def cell_name(condition, world, seed):
    return '%s/%s/seed %d' % (condition, world, seed)


def store_cell(out_dir, record):
    """Write a cell record atomically: a cell file is either complete or absent."""
    path = cell_path(out_dir, record['condition'], record['world'], record['seed'])
    tmp = '%s.%d.tmp' % (path, os.getpid())
    with open(tmp, 'w') as f:
        json.dump(jsonable(record), f)
    os.replace(tmp, path)


def compute_cell(config, condition, world, seed, cell_fn=None):
    """Run one cell (``cell_fn`` defaults to :func:`run_cell`); return its JSON-ready record."""
    return jsonable((cell_fn or run_cell)(config, condition, world, seed))
