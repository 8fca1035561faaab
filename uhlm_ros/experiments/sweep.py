"""Conditions x worlds x seeds, in parallel processes, resumable: one JSON file per cell.

A cell is one seed of one condition in one world:

1. ``learn``: ``episodes`` episodes with learning carried across them (world seed = seed);
2. ``frozen``: ``repeat`` episodes from new start positions (world seed = seed +
   ``REPEAT_SEED_OFFSET``, a different draw of the world's start jitter) with the learned model
   frozen (greedy, no learning); for MLP-ART-RL each judged step whose output no cluster
   recognises (distance > r) with a non-zero award is counted as a cluster the frozen model
   *would* have needed (``clusters_needed``);
3. ``unfrozen``: the same new start positions again, learning on, counting new clusters.
"""
from dataclasses import asdict, dataclass, field
import json
import multiprocessing
import os
import time

from sim_node.world import list_worlds, load_world
from uhlm_ros import learners
from uhlm_ros.experiments.headless import build_learner, FrozenLearner, run_headless, RunConfig
from uhlm_ros.runlog import jsonable

SCHEMA = 1
# Modules whose code decides what a cell computes; their hash is part of a cell's signature, so
# a stored cell is recomputed after any change to them.
# What a cell's result depends on (test_experiments_sweep checks that every module a headless
# run loads is here). The navigation, models and learners packages count whole.
CODE_MODULES = ('sim_node.world', 'sim_node.worldfile', 'sim_node.geometry',
                'sim_node.timing', 'uhlm_ros.experiments.headless',
                'uhlm_ros.experiments.sweep', 'uhlm_ros.navigation', 'uhlm_ros.params',
                'uhlm_ros.models', 'uhlm_ros.learners', 'uhlm_ros.records', 'uhlm_ros.runlog',
                'sim_node.records')
REPEAT_SEED_OFFSET = 10000
HELD_OUT_WORLDS = ('u_trap', 'cluttered', 'double_u', 'maze')
SMALL_ZONE = {'target_far': 1.0, 'obstacle_far': 1.2}


@dataclass(frozen=True)
class Condition:
    """A named learner with controller overrides (ROS parameter names: run-time parameters and
    the learner's own) and critic overrides."""

    name: str
    learner: str
    controller: dict = field(default_factory=dict)
    label: str = ''
    critic: dict = field(default_factory=dict)


class _Conditions(dict):
    """The named presets below plus one condition per registered learner (its defaults), a
    learner registered later (in a test module, say) included."""

    def __missing__(self, name):
        if name in learners.names():
            return Condition(name, name, {}, learners.get(name).label)
        raise KeyError(name)

    def __contains__(self, name):
        return dict.__contains__(self, name) or name in learners.names()


# The critic setting of the anchors' and uhlm's presets: progress only (see docs/results.md:
# with the default 'tiebreak' a turn in place facing a visible target earns +1 per step, which
# TD learners that sum a maneuver's awards learn to farm).
PROGRESS_ONLY = {'visibility': 'off'}
# Chosen by uhlm_ros.experiments.tune (tuning worlds, tuning seeds, the same number of
# candidates per learner); docs/results.md has the table.
TUNED = {
    'uhlm': {'iterations': 5},
    'rnn_rl': {'gamma': 0.7},
    'td_falcon': {'rho_state': 0.97, 'exploration_decay': 0.95},
    'qlearning': {},
}

# Issue 9b: a critic that values a detour. The progress award (+1 closer, -1 farther) minus a
# step cost of 1 gives 0 / -2 per step (-1 for a turn in place): over a path its sum is about
# -(steps - straight-line steps), so a semi-MDP return with gamma near 1 compares the sides of
# a hit point by steps to the goal. The paper's award stays the default of every other
# condition.
DETOUR = {'visibility': 'off', 'step_cost': 1.0}
# The actor-critics' model-zone settings of issue 9b (the base of the detour grid): the side at a
# hit point only, following the rule's own action until a situation's value is known (rule
# prior), one count-based trial of each alternative per recognised situation instead of random
# exploration, the first return as a new cluster's value, gamma near 1, no replay (0 is a real
# award on the detour critic).
DETOUR_MODEL = {'decisions': 'hit', 'rule_prior': 0.1, 'try_alternatives': 1,
                'value_init': 'first', 'gamma': 0.99, 'replay': False, 'exploration': 0.0,
                'iterations': 5}
# Chosen by `python -m uhlm_ros.experiments.tune --grid detour` (tuning worlds one_obstacle,
# multi_obstacle, corridor; tuning seeds 100-104; BUDGET = 8 candidates each; ranked by success,
# then steps): both actor-critics do best steering early in the band (their side choice loses
# 5-10 % success on corridor); docs/results.md has the table.
TUNED_DETOUR = {
    'uhlm': dict(DETOUR_MODEL, decisions='band'),
    'rnn_rl': dict(DETOUR_MODEL, decisions='band', returns='episode'),
    'td_falcon': dict(TUNED['td_falcon'], exploration=0.05),
    'qlearning': {'exploration': 0.0},
}

# Issue 9d: mazes, where a wrong side at a hit point costs a dead end, a loop or the whole
# episode. The detour critic plus a goal award of one episode's worth of steps (120 s / 0.5 s):
# a timeout then costs what it should (a decision whose episode missed the goal has a return
# about GOAL_AWARD below one whose episode reached it), where with the step cost alone a
# decision late in a timed-out episode looks cheaper than an early one of a success.
MAZE = dict(DETOUR, goal_award=240.0)
# The side at a hit point, the rule as the prior: Monte Carlo returns (a dead end shows up many
# decisions later), gamma near 1 over one episode, a count-based trial of the other side only at
# a recognised situation whose value says its outcomes were bad (V < 0 on the maze critic: the
# goal was mostly missed from there), the actor credited only beyond a margin of noise, and the
# goal distance and bearing weighted up in the situation vector so that hit points in different
# places of a maze are different situations. uhlm.py documents each against the paper.
# rule_prior 0.3, not DETOUR_MODEL's 0.1: the fresh actor's LEFT/RIGHT outputs differ by up to
# 0.18 (init_gain 3, jitter 2), so with 0.1 a fresh learner overrode the rule's side at up to
# 36 % of hit points before learning anything (measured on random inputs, seeds 100-119; 0.3
# follows the rule at all of them, test_learners_maze checks it).
MAZE_MODEL = dict(DETOUR_MODEL, rule_prior=0.3, returns='episode', gamma=0.999,
                  trial_when='bad', bad_value=0.0, credit_margin=40.0, goal_weight=3.0)
# Chosen by `python -m uhlm_ros.experiments.tune --grid maze` (tuning mazes narrows, spiral,
# rooms, zigzag, serpentine of test/worlds; tuning seeds 100-102; 8 candidates each; ranked by
# success, then steps; docs/results.md, "Issue 9d"): uhlm one trial per episode (success 0.570
# against the rules' 0.527), qlearning gamma 0.999 (0.453; gamma 0.99 gives the same episodes).
TUNED_MAZE = {
    'uhlm': dict(MAZE_MODEL, trials_per_episode=1),
    'qlearning': {'gamma': 0.999},
}

# Issue 9e: hit-point situations that recur. The learners' conditions of this round pin the
# boundary rule base (another rule base may become the default), 'rules_boundary' is that rule
# base without learning. PLACE_MODEL: MAZE_MODEL with ART-2 clustering the *place* of a hit
# (position relative to the goal over the arena, the wall's and the goal's directions: a
# departure from the paper's inputs, uhlm.py says where) at a vigilance of one hit region
# (0.15 on a 12 m arena: on the tuning mazes 5-7 clusters of about 6 visits each on narrows
# against 15 of 1-2 with the inputs; docs/results.md, "Issue 9e"), and the actor credited by
# the executed side's return against the other side's tried at the same place.
BOUNDARY = {'rules': 'boundary'}
MAP = {'rules': 'map'}
PLACE_MODEL = dict(MAZE_MODEL, situation='place', vigilance=0.15, baseline='other_side',
                   trials_per_episode=1)
# TD-FALCON on the maze critic: the published parameters (td_falcon.py) but the reward scale
# (the maze returns are about +-240, the bounded Q rule needs them in [-1, 1]).
FALCON_MAZE = {'reward_scale': 240.0}
# Chosen by `python -m uhlm_ros.experiments.tune --grid place` (tuning material only: 20
# tuning worlds, seeds 100-101, 8 candidates each, ranked by success then steps; the rules
# 0.606; docs/results.md, "Issue 9e", and docs/tuning_place.json): uhlm with the per-place
# memory choosing and no per-episode trial limit (0.772), qlearning its defaults (0.618),
# TD-FALCON discount 0.99 (0.649).
TUNED_PLACE = {
    'uhlm': dict(PLACE_MODEL, memory_choice=True, trials_per_episode=0),
    'qlearning': {},
    'td_falcon': dict(FALCON_MAZE, discount=0.99),
}

_PRESETS = (
    Condition('mlp_art_rl_1', 'mlp_art_rl', {'iterations': 1},
              'MLP-ART-RL, 1 EBP iteration (paper)'),
    Condition('mlp_art_rl_5', 'mlp_art_rl', {'iterations': 5},
              'MLP-ART-RL, 5 EBP iterations (paper)'),
    Condition('mlp_1', 'mlp', {'iterations': 1}, 'plain MLP, 1 iteration (paper comparison)'),
    Condition('mlp_5', 'mlp', {'iterations': 5}, 'plain MLP, 5 iterations'),
    Condition('mlp_50', 'mlp', {'iterations': 50}, 'plain MLP, 50 iterations'),
    Condition('mlp_rl', 'mlp_rl', {'iterations': 1}, 'MLP-RL (EBP/EBPP + memory, no ART)'),
    Condition('rules', 'rules', {}, 'rules only (goal seeking in the model zone)'),
    Condition('random', 'random', {}, 'random action in the model zone (floor)'),
    Condition('mlp_art_rl_current_award_1', 'mlp_art_rl_current_award', {'iterations': 1},
              'improved: MLP-ART-RL, current award decides EBP/EBPP, 1 iteration'),
    Condition('mlp_art_rl_current_award_5', 'mlp_art_rl_current_award', {'iterations': 5},
              'improved: MLP-ART-RL, current award decides EBP/EBPP, 5 iterations'),
    Condition('mlp_art_rl_eps_1', 'mlp_art_rl', {'iterations': 1, 'epsilon': 0.1},
              'ablation: literal MLP-ART-RL with 10% random exploration, 1 iteration'),
    Condition('mlp_art_rl_current_award_eps_1', 'mlp_art_rl_current_award',
              {'iterations': 1, 'epsilon': 0.1},
              'improved: current award decides EBP/EBPP, 10% random exploration, 1 iteration'),
    # Chosen by uhlm_ros.experiments.tune on the tuning worlds and tuning seeds 100..104 only:
    # the best of its grid (current award, 10% exploration, a smaller model zone).
    Condition('mlp_art_rl_tuned', 'mlp_art_rl_current_award',
              dict(SMALL_ZONE, iterations=1, epsilon=0.1),
              'improved + tuned: current award, 10% exploration, smaller model zone '
              '(target_far 1.0, obstacle_far 1.2)'),
    # Controls for the smaller model zone: does the zone, or the learning, make the gain?
    Condition('mlp_art_rl_1_small_zone', 'mlp_art_rl', dict(SMALL_ZONE, iterations=1),
              'control: literal MLP-ART-RL in the smaller model zone'),
    Condition('mlp_1_small_zone', 'mlp', dict(SMALL_ZONE, iterations=1),
              'control: plain MLP (1 iteration) in the smaller model zone'),
    Condition('random_small_zone', 'random', dict(SMALL_ZONE),
              'control: random floor in the smaller model zone'),
    Condition('mlp_target_action_5', 'mlp_target_action', {'iterations': 5},
              'improved plain MLP: EBP toward the taken action (one-hot) on +1, 5 iterations'),
    Condition('bug2', 'bug2', {}, 'Bug2 (m-line), classical complete algorithm, no learning'),
    # Issue 8e: the rule base alone steering along the plan of an episode map (rules: map).
    Condition('rules_map', 'rules', {'rules': 'map'},
              'rules only, map rule base (shortest path on a map of the episode)'),
    # The paper-literal reproduction: today's simple rules (rules:=simple), bit for bit.
    Condition('rules_simple', 'rules', {'rules': 'simple'},
              'literal: simple rules only (goal seeking in the model zone)'),
    Condition('random_simple', 'random', {'rules': 'simple'},
              'literal: simple rules, random action in the model zone'),
    Condition('qlearning_simple', 'qlearning', {'rules': 'simple', 'semi_mdp': False},
              'literal: simple rules, tabular Q-learning in the model zone'),
    Condition('mlp_art_rl_1_simple', 'mlp_art_rl', {'rules': 'simple', 'iterations': 1},
              'literal: simple rules, MLP-ART-RL, 1 EBP iteration (paper)'),
    Condition('mlp_art_rl_5_simple', 'mlp_art_rl', {'rules': 'simple', 'iterations': 5},
              'literal: simple rules, MLP-ART-RL, 5 EBP iterations (paper)'),
    Condition('mlp_1_simple', 'mlp', {'rules': 'simple', 'iterations': 1},
              'literal: simple rules, plain MLP, 1 iteration (paper comparison)'),
    # The actor-critic learners and the anchors, tuned with the same budget (TUNED), on the
    # default critic and on the progress-only critic.
    Condition('uhlm_tuned', 'uhlm', TUNED['uhlm'], 'uhlm (actor-critic MLP-ART-RL), tuned'),
    Condition('rnn_rl_tuned', 'rnn_rl', TUNED['rnn_rl'], 'RNN-RL (Elman actor), tuned'),
    Condition('td_falcon_tuned', 'td_falcon', TUNED['td_falcon'], 'TD-FALCON anchor, tuned'),
    Condition('qlearning_tuned', 'qlearning', TUNED['qlearning'],
              'tabular Q-learning anchor (semi-MDP credit), tuned'),
    Condition('uhlm_progress', 'uhlm', TUNED['uhlm'], 'uhlm, tuned, progress-only critic',
              PROGRESS_ONLY),
    Condition('rnn_rl_progress', 'rnn_rl', TUNED['rnn_rl'], 'RNN-RL, tuned, progress-only '
              'critic', PROGRESS_ONLY),
    Condition('td_falcon_progress', 'td_falcon', TUNED['td_falcon'],
              'TD-FALCON, tuned, progress-only critic', PROGRESS_ONLY),
    Condition('qlearning_progress', 'qlearning', TUNED['qlearning'],
              'Q-learning, tuned, progress-only critic', PROGRESS_ONLY),
    Condition('rules_progress', 'rules', {}, 'rules only, progress-only critic (the same '
              'episodes as rules: the critic does not act)', PROGRESS_ONLY),
    # Issue 9b: the detour critic and the side choice, every learner tuned on it with the same
    # budget (TUNED_DETOUR).
    Condition('uhlm_detour', 'uhlm', TUNED_DETOUR['uhlm'], 'uhlm steering early in the band, '
              'detour critic (step cost), rule prior, count-based trial, tuned', DETOUR),
    Condition('rnn_rl_detour', 'rnn_rl', TUNED_DETOUR['rnn_rl'], 'RNN-RL steering early in '
              'the band, detour critic, rule prior, count-based trial, episode returns, tuned',
              DETOUR),
    Condition('td_falcon_detour', 'td_falcon', TUNED_DETOUR['td_falcon'],
              'TD-FALCON, tuned on the detour critic', DETOUR),
    Condition('qlearning_detour', 'qlearning', TUNED_DETOUR['qlearning'],
              'Q-learning, tuned on the detour critic', DETOUR),
    # Issue 9d: the side at a hit point where it is worth an episode (mazes), on the maze critic
    # (MAZE); tuned on tuning mazes only (TUNED_MAZE). 'rules_maze' is rules on the same critic
    # (the critic does not act: the same episodes as 'rules').
    Condition('uhlm_maze', 'uhlm', dict(TUNED_MAZE['uhlm'], **BOUNDARY),
              'uhlm choosing the side at hit points, maze critic (goal award), rule prior, '
              'trials only where outcomes were bad, episode returns, tuned on tuning mazes',
              MAZE),
    # Issue 9e: qlearning_maze re-tuned with uhlm_place and td_falcon_maze (TUNED_PLACE).
    Condition('qlearning_maze', 'qlearning', dict(TUNED_PLACE['qlearning'], **BOUNDARY),
              'Q-learning, maze critic, tuned on tuning material with the same budget', MAZE),
    Condition('rules_boundary', 'rules', dict(BOUNDARY),
              'rules only, the boundary rule base pinned (the base of the 9e learners)', MAZE),
    Condition('uhlm_place', 'uhlm', dict(TUNED_PLACE['uhlm'], **BOUNDARY),
              'uhlm choosing the side at hit points, ART-2 over the place of a hit, credit '
              'against the other side tried there, maze critic, tuned on tuning material',
              MAZE),
    Condition('td_falcon_maze', 'td_falcon', dict(TUNED_PLACE['td_falcon'], **BOUNDARY),
              'TD-FALCON, maze critic (reward scale), tuned on tuning material with the same '
              'budget', MAZE),
    # Issue 9f: the learners on the map rule base (the default since issue 8e), which leaves
    # the side at a hit point almost no weight (always-left and always-right gave the same
    # episodes) but repeats each episode's exploration: its map starts empty every episode.
    # uhlm_memory is uhlm_place (TUNED_PLACE, nothing re-tuned) with map_memory: ART-2 over the
    # obstacle points of earlier episodes' maps, the next map starting from them (uhlm.py,
    # "Map memory"; a departure from the paper). uhlm_map is the same learner without the
    # memory (the ablation: what the actor-critic adds on the map), the anchors keep their
    # TUNED_PLACE parameters with the map pinned, 'rules_map' is the base without learning.
    Condition('uhlm_memory', 'uhlm', dict(TUNED_PLACE['uhlm'], map_memory=True, **MAP),
              'uhlm_place on the map rule base with map_memory (obstacle points of earlier '
              'episodes start each map)', MAZE),
    Condition('uhlm_map', 'uhlm', dict(TUNED_PLACE['uhlm'], **MAP),
              'uhlm_place on the map rule base, no map memory (ablation)', MAZE),
    Condition('qlearning_map', 'qlearning', dict(TUNED_PLACE['qlearning'], **MAP),
              'Q-learning, maze critic, TUNED_PLACE parameters, map rule base', MAZE),
    Condition('td_falcon_map', 'td_falcon', dict(TUNED_PLACE['td_falcon'], **MAP),
              'TD-FALCON, maze critic, TUNED_PLACE parameters, map rule base', MAZE),
)
CONDITIONS = _Conditions({c.name: c for c in _PRESETS})
# 'qlearning' keeps its earlier meaning (one-step credit), so its figures do not change.
CONDITIONS['qlearning'] = Condition('qlearning', 'qlearning', {'semi_mdp': False},
                                    'tabular Q-learning (discretised state, one-step credit)')
for _name in learners.names():
    if _name not in CONDITIONS:
        CONDITIONS[_name] = CONDITIONS[_name]
DEFAULT_CONDITIONS = tuple(dict.keys(CONDITIONS))


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep runs; ``signature`` must match for a stored cell to be reused."""

    conditions: tuple = DEFAULT_CONDITIONS
    worlds: tuple = ()
    seeds: int = 10
    episodes: int = 20
    repeat: int = 5
    code: str = ''             # fingerprint of the code (filled in by the main process)
    rules: str = ''            # '' (each condition's own) or a rule base forced on every one

    def __post_init__(self):
        if not self.code:
            object.__setattr__(self, 'code', code_fingerprint())
        unknown = [c for c in self.conditions if c not in CONDITIONS]
        if unknown:
            raise ValueError('unknown condition(s) %s; known: %s'
                             % (', '.join(unknown), ', '.join(CONDITIONS)))
        if not self.worlds:
            object.__setattr__(self, 'worlds', tuple(sorted(list_worlds())))
        shipped = list_worlds()
        for w in self.worlds:
            if w in shipped:
                continue
            if not (w.endswith('.yaml') or os.sep in w) or not os.path.isfile(w):
                raise ValueError('unknown world %s: neither a shipped world (%s) nor a world '
                                 'file' % (w, ', '.join(shipped)))
            load_world(w)        # WorldError (a ValueError) names the file and the field
        labels = [world_label(w) for w in self.worlds]
        if len(set(labels)) != len(labels):
            raise ValueError('two worlds share the name %s' % ', '.join(
                sorted({x for x in labels if labels.count(x) > 1})))
        if self.rules not in ('', 'simple', 'boundary', 'map'):
            raise ValueError("rules must be simple, boundary or map, got %r" % (self.rules,))
        if self.seeds < 1 or self.episodes < 1 or self.repeat < 0:
            raise ValueError('need seeds >= 1, episodes >= 1, repeat >= 0')

    def controller(self, condition):
        """The controller overrides of ``condition`` in this sweep (``rules`` forced if set)."""
        values = dict(CONDITIONS[condition].controller)
        if self.rules:
            values['rules'] = self.rules
        return values

    def cells(self):
        return [(c, w, s) for c in self.conditions for w in self.worlds
                for s in range(self.seeds)]

    def signature(self, condition, world=None):
        cond = CONDITIONS[condition]
        sig = dict(schema=SCHEMA, episodes=self.episodes, repeat=self.repeat,
                   learner=cond.learner, controller=self.controller(condition), code=self.code)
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
        model = getattr(self.inner, 'model', None)
        art = getattr(model, 'art_', None)
        if art is not None and award != 0 and y is not None:
            _, dist = art._nearest(y)
            if dist > model.vigilance_:
                self.needed += 1
        return None


def _rows(recorder, phase, trajectories):
    rows = []
    for e in recorder.episodes:
        row = asdict(e)
        row['phase'] = phase
        rows.append(row)
    out = dict(episodes=rows)
    if trajectories:
        out['trajectories'] = [[[round(float(x), 2), round(float(y), 2)] for x, y in t]
                               for t in recorder.trajectories()]
        out['markers'] = [[round(x, 2), round(y, 2), a] for x, y, a in recorder.markers]
    out['award_components'] = dict(recorder.award_components)
    out['award_parameters'] = dict(recorder.award_parameters)
    return out


def run_cell(config, condition, world, seed, trajectories=None):
    """Run one cell; return its JSON-ready record (episode rows of every phase)."""
    cond = CONDITIONS[condition]
    keep = (seed == 0) if trajectories is None else trajectories
    t0 = time.perf_counter()
    run = RunConfig(world=world, episodes=config.episodes, seed=seed, learner=cond.learner,
                    controller=config.controller(condition), critic=dict(cond.critic))
    learner = build_learner(run)
    # run_headless ends every episode for the learner itself (once, as the node does)
    learn_rec, learner = run_headless(run, learner=learner)
    record = dict(condition=condition, world=world_label(world), seed=seed,
                  signature=config.signature(condition, world), phases={},
                  critic=run.critic_values())
    record['phases']['learn'] = _rows(learn_rec, 'learn', keep)
    if config.repeat:
        new = RunConfig(world=world, episodes=config.repeat, seed=seed + REPEAT_SEED_OFFSET,
                        learner=cond.learner, controller=config.controller(condition),
                        critic=dict(cond.critic))
        probe = _ProbeFrozen(learner)
        explore = getattr(learner, 'explore', None)
        if explore is not None:
            learner.explore = False       # the frozen Q-learner acts greedily
        frozen_rec, _ = run_headless(new, learner=probe)
        if explore is not None:
            learner.explore = explore
        frozen = _rows(frozen_rec, 'frozen', keep)
        frozen['clusters_needed'] = probe.needed
        record['phases']['frozen'] = frozen
        unfrozen_rec, _ = run_headless(new, learner=learner)
        record['phases']['unfrozen'] = _rows(unfrozen_rec, 'unfrozen', keep)
    record['clusters_after_learning'] = int(learner.n_clusters)
    record['wall_time'] = time.perf_counter() - t0
    return record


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


# --- Execution engine (issue 11): where cells run, retries, progress, cell files. ------------
# The cells run in a local process pool (the default), in-process (one worker) or on a Dask
# cluster (``scheduler``, see uhlm_ros.experiments.distributed). Every path yields results to
# the submitting process, which alone writes the cell files: workers need no shared file system.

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


def _guarded(args):
    """Pool task: ('ok', record) or ('error', traceback text), so a failure is a result."""
    import traceback
    try:
        return 'ok', compute_cell(*args)
    except Exception:
        return 'error', traceback.format_exc()


def _local_results(config, todo, workers, cell_fn, note):
    """Yield (cell, record, None) or (cell, None, traceback) per cell, each tried twice."""
    attempts = {cell: 0 for cell in todo}
    if workers <= 1 or len(todo) <= 1:
        for cell in todo:
            while True:
                attempts[cell] += 1
                status, value = _guarded((config,) + cell + (cell_fn,))
                if status == 'ok' or attempts[cell] >= 2:
                    break
                note('cell %s failed, retrying once' % cell_name(*cell))
            yield (cell, value, None) if status == 'ok' else (cell, None, value)
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool
    ctx = multiprocessing.get_context('spawn')
    pending = list(todo)
    while pending:       # a pool broken by a killed worker is replaced (once per cell attempt)
        pool = ProcessPoolExecutor(workers, mp_context=ctx)
        try:
            futures = {}
            for cell in pending:
                attempts[cell] += 1
                futures[pool.submit(_guarded, (config,) + cell + (cell_fn,))] = cell
            pending, broken = [], False
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    cell = futures.pop(fut)
                    try:
                        status, value = fut.result()
                    except BrokenProcessPool:
                        # Every queued cell fails with the pool, not only the in-flight ones.
                        status, value, broken = 'error', 'a local worker process died', True
                    if status == 'ok':
                        yield cell, value, None
                    elif attempts[cell] >= 2:
                        yield cell, None, value
                    elif broken:
                        pending.append(cell)
                    else:
                        note('cell %s failed, retrying once' % cell_name(*cell))
                        attempts[cell] += 1
                        futures[pool.submit(_guarded, (config,) + cell + (cell_fn,))] = cell
            if pending:
                note('a local worker process died: %d unfinished cells go to a new pool'
                     % len(pending))
        finally:       # on an interrupt, queued cells are dropped instead of waited for
            pool.shutdown(wait=True, cancel_futures=True)


def run_sweep(config, out_dir, workers=2, progress=True, scheduler=None, cell_fn=None):
    """Run every cell not yet stored in ``out_dir/cells``; return (records, n_computed).

    ``scheduler``: None (local processes, ``workers`` of them), ``'local:N'`` (a Dask
    ``LocalCluster`` of N worker processes) or a Dask scheduler address (``tcp://host:8786``).
    A failing cell is retried once; cells failing twice raise :class:`SweepFailed` after every
    other cell is stored. ``cell_fn(config, condition, world, seed)`` replaces :func:`run_cell`
    (tests inject failures with it; it must be importable on the workers).
    """
    from uhlm_ros.progress import progress as progress_bar
    os.makedirs(os.path.join(out_dir, 'cells'), exist_ok=True)
    cells = config.cells()
    todo = [(c, w, s) for c, w, s in cells if load_cell(out_dir, config, c, w, s) is None]
    failures = []
    computed = 0
    with progress_bar(len(todo), desc='cells', unit='cell', disable=not progress) as bar:

        def note(line):          # a line above the bar, on the bar's stream (quiet if disabled)
            if not bar.disable:
                bar.write(line, file=bar.fp)
        if len(todo) < len(cells):
            note('%d of %d cells already stored, not recomputed'
                 % (len(cells) - len(todo), len(cells)))
        if todo:
            if scheduler:
                from uhlm_ros.experiments.distributed import dask_results
                results = dask_results(config, todo, scheduler, cell_fn, note)
            else:
                results = _local_results(config, todo, workers, cell_fn, note)
            for cell, record, error in results:
                if record is not None:
                    store_cell(out_dir, record)
                    computed += 1
                else:
                    failures.append((cell, error))
                    note('cell %s failed twice' % cell_name(*cell))
                bar.set_postfix_str(cell_name(*cell), refresh=False)
                bar.update(1)
    if failures:
        raise SweepFailed(failures, computed, len(cells), out_dir)
    records = [load_cell(out_dir, config, c, w, s) for c, w, s in cells]
    if any(r is None for r in records):
        raise RuntimeError('some cells were not written to %s' % out_dir)
    return records, computed
