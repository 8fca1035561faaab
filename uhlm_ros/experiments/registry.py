"""The experiment registry: every condition the project measures, as data, grouped by study.

A *condition* is a learner with controller overrides (ROS parameter names), a rule base named
explicitly, critic overrides, the study it belongs to and a one-line label. A *study* is a set
of conditions with the worlds it is judged on and the paired comparisons its report prints.

=============  ==================================================================================
study          what it answers
=============  ==================================================================================
``paper``      the paper's literal model and its comparisons (``rules: simple``, the paper's
               hybrid): does MLP-ART-RL learn, and beat a plain MLP, MLP-RL and Q-learning?
``navigation`` the rule bases alone and Bug2: which gets the robot to the goal
``learning``   the headline: the current learners and their anchors on the current rule base
               (``rules: map``), and the map memory against its ablation
``sample_      what a learner learns on its own: every learner, the project's and deep RL's
efficiency``   (Stable-Baselines3 DQN and PPO through ``UHLMNav-v0``), on one budget of
               environment steps, (a) in charge (``rules: none``) and (b) in the paper's hybrid
               (``rules: simple``); frozen afterwards on held-out worlds
=============  ==================================================================================

``uhlm-experiments --list`` prints this registry; ``--study NAME`` runs one study. A variant
that loses is deleted from here, with a line in ``docs/history.md``.
"""
from dataclasses import dataclass, field

from uhlm_ros import learners
from uhlm_ros.experiments import deep_rl
from uhlm_ros.navigation.agent import RULE_BASES
from uhlm_ros.params import check_values, controller_params, CRITIC_PARAMS

# Worlds no tuning has seen: a learner is judged on these.
HELD_OUT_WORLDS = ('u_trap', 'cluttered', 'double_u', 'maze')
# World files outside sim_node/worlds kept for held-out evaluation (test/worlds), by their
# name: tuning refuses them under any path.
HELD_OUT_FILES = ('traffic_held_out',)
ALL_SHIPPED = ('cluttered', 'corridor', 'double_u', 'maze', 'multi_obstacle', 'one_obstacle',
               'u_trap')

# The critic of the learning study: progress without the visibility tie-break, a step cost of
# 1 and a goal award of one episode's worth of steps (120 s / 0.5 s). A decision's return then
# counts the steps to the goal, and a timeout costs what it should. The paper's award (the
# critic's defaults) stays the critic of the other studies.
MAZE_CRITIC = {'visibility': 'off', 'step_cost': 1.0, 'goal_award': 240.0}
# The learners' parameters in the learning study, chosen by ``python -m
# uhlm_ros.experiments.tune --grid place`` on tuning material only (docs/tuning_place.json,
# 8 candidates each) and not re-tuned for the map. uhlm: the side at a hit point against the
# rule as a prior, ART-2 over the place of a hit, Monte Carlo returns credited against the other
# side tried at the same place, the per-place award memory choosing (learners/uhlm.py).
UHLM_PLACE = dict(decisions='hit', rule_prior=0.3, try_alternatives=1, value_init='first',
                  gamma=0.999, replay=False, exploration=0.0, iterations=5, returns='episode',
                  trial_when='bad', bad_value=0.0, credit_margin=40.0, goal_weight=3.0,
                  situation='place', vigilance=0.15, baseline='other_side',
                  memory_choice=True, trials_per_episode=0)
# TD-FALCON: the published parameters with the reward scale of the maze critic's returns
# (about +-240; its bounded Q rule needs [-1, 1]) and the tuned discount.
TD_FALCON_PLACE = {'reward_scale': 240.0, 'discount': 0.99}
# The map memory is the default (map.memory); the rule base alone and the anchors the memory
# was measured against keep the map without it, as they were measured.
NO_MEMORY = {'map.memory': False}
# The sample-efficiency study's candidate learner in charge (uhlm_prior).
UHLM_PRIOR = {'rule_prior': 0.3, 'exploration_decay': 0.97, 'exploration_min': 0.1}
# Learners that learn outside the Agent, through UHLMNav-v0 (experiments.deep_rl): their
# params are the rows of deep_rl.TABLES (and options of the environment).
GYM_LEARNERS = tuple(deep_rl.ALGORITHMS)
# DQN with a high replay ratio: 1 gradient step per environment step instead of 1 per 4
# (Kielak 2020: more updates per sample close much of the gap to sample-efficient methods).
DQN_REPLAY = {'train_freq': 1, 'gradient_steps': 1}
# DQN tuned in charge at the budget uhlm_prior was tuned on (python -m
# uhlm_ros.experiments.tune --grid in_charge: 10 candidates each on one_obstacle's tuning seeds
# 100-101, 20k steps; docs/tuning_in_charge.json): epsilon falls over half the budget.
DQN_TUNED = {'exploration_fraction': 0.5}
# PPO tuned the same way (the same grid, 10 candidates): a discount of 0.95 instead of 0.99;
# the other nine candidates reached the goal in none of their last 20 episodes.
PPO_TUNED = {'gamma': 0.95}
# The awards a learner in charge learns from. *paper*: section IV's, +1 for a step closer to
# the target or, with no measurable move, for seeing it, -1 for a step farther away, nothing for
# reaching it. A learner that maximises its return is paid more for never arriving: a robot
# pressed into an obstacle with the target visible past its edge, or turning in place in view of
# it, earns +1 a step for as long as the episode lasts (docs/results.md measures the frozen
# policy doing the first). *aligned*, a departure: the paper's progress award without its
# visibility tie-break (visibility off: +1 closer, -1 farther, 0 no measurable move), -1 more on
# a step with no measurable move, -1 more on a step with a contact (a move stopped at an
# obstacle), and +10 on the step that reaches the goal, so the return is highest for reaching
# the goal soon. (With the tie-break kept, a turn in place in view of the target nets 0, and
# the frozen policy turns in place instead: docs/results.md.)
ALIGNED_AWARD = {'visibility': 'off', 'no_progress_award': -1.0, 'collision_award': -1.0,
                 'goal_award': 10.0}
AWARDS = {'paper': {}, 'aligned': ALIGNED_AWARD}
# The in-charge grid run again with every candidate on the aligned award (tune --grid in_charge
# --award aligned, docs/tuning_in_charge_aligned.json): each learner's best candidate.
UHLM_ALIGNED = {'rule_prior': 0.3, 'max_clusters': 400}
DQN_ALIGNED = {'train_freq': 1, 'hidden': 128}
PPO_ALIGNED = {'gamma': 0.95}


@dataclass(frozen=True)
class Condition:
    """One measured configuration. ``params`` are controller overrides other than the rule
    base (run-time parameters and the learner's own); ``critic`` the critic's."""

    name: str
    study: str
    learner: str
    rules: str
    label: str
    params: dict = field(default_factory=dict)
    critic: dict = field(default_factory=dict)

    def __post_init__(self):
        check_condition(self)

    def controller(self):
        """The controller overrides: ``params`` with the rule base."""
        return dict(self.params, rules=self.rules)


@dataclass(frozen=True)
class Study:
    """A set of conditions, the worlds it is judged on and its paired comparisons (a, b,
    metric, higher is better)."""

    name: str
    label: str
    conditions: tuple
    worlds: tuple
    pairs: tuple = ()
    budget: int = 0          # > 0: each cell learns for this many environment steps
    held_out: tuple = ()     # worlds each learned cell is measured on once, frozen


def check_condition(cond):
    """ValueError, in one line naming the condition, for an unknown learner, rule base, study
    or parameter, or a value its table refuses."""
    if cond.rules not in RULE_BASES:
        raise ValueError('condition %s: rules must be one of %s, got %r'
                         % (cond.name, ', '.join(RULE_BASES), cond.rules))
    if 'rules' in cond.params:
        raise ValueError('condition %s: the rule base goes in rules, not params' % cond.name)
    if cond.learner in GYM_LEARNERS:
        try:
            deep_rl.check_condition_params(cond)
        except ValueError as exc:
            raise ValueError('condition %s (learner %s): %s' % (cond.name, cond.learner, exc)) \
                from None
        return
    if cond.learner not in learners.names():
        raise ValueError('condition %s: unknown learner %r' % (cond.name, cond.learner))
    try:
        check_values(controller_params(cond.learner), cond.controller())
        check_values(CRITIC_PARAMS, cond.critic)
    except ValueError as exc:
        raise ValueError('condition %s (learner %s): %s' % (cond.name, cond.learner, exc)) \
            from None


_SIMPLE = 'simple'
# Setting (b) of the sample-efficiency study reuses the paper study's rows of these learners.
_PAPER_ROWS = {('mlp_art_rl', 'simple'): 'mlp_art_rl_1', ('qlearning', 'simple'):
               'qlearning_simple', ('random', 'simple'): 'random_simple'}


def efficiency_condition(learner, setting):
    """The sample-efficiency study's condition of a row (``EFFICIENCY_LEARNERS``) in a
    setting (``agent``: in charge; ``simple``: the paper's hybrid)."""
    return _PAPER_ROWS.get((learner, setting), '%s_%s' % (learner, setting))


_CONDITIONS = (
    # -- paper: the literal model on the paper's hybrid (rules near obstacles, goal seeking far
    # from everything, the model in between), the paper's award
    Condition('mlp_art_rl_1', 'paper', 'mlp_art_rl', _SIMPLE,
              'MLP-ART-RL, 1 EBP iteration (the paper)', {'iterations': 1}),
    Condition('mlp_art_rl_5', 'paper', 'mlp_art_rl', _SIMPLE,
              'MLP-ART-RL, 5 EBP iterations (the paper)', {'iterations': 5}),
    Condition('mlp_1', 'paper', 'mlp', _SIMPLE,
              'plain MLP, 1 iteration (the paper\'s comparison)', {'iterations': 1}),
    Condition('mlp_5', 'paper', 'mlp', _SIMPLE, 'plain MLP, 5 iterations', {'iterations': 5}),
    Condition('mlp_50', 'paper', 'mlp', _SIMPLE, 'plain MLP, 50 iterations',
              {'iterations': 50}),
    Condition('mlp_rl', 'paper', 'mlp_rl', _SIMPLE,
              'MLP-RL: EBP/EBPP with the memory of the last award, no ART', {'iterations': 1}),
    Condition('qlearning_simple', 'paper', 'qlearning', _SIMPLE,
              'tabular Q-learning on a discretised 15-vector, one-step credit (classical RL)',
              {'semi_mdp': False}),
    Condition('random_simple', 'paper', 'random', _SIMPLE,
              'a seeded random action in the model zone (the floor)'),
    Condition('rules_simple', 'paper', 'rules', _SIMPLE,
              'no learning: goal seeking in the model zone too'),
    # -- navigation: the rule bases alone, and the classical complete algorithm
    Condition('rules_boundary', 'navigation', 'rules', 'boundary',
              'boundary following with a leave rule, no learning'),
    Condition('rules_map', 'navigation', 'rules', 'map',
              'boundary rules steering along the shortest path on a map of the episode',
              NO_MEMORY),
    Condition('bug2', 'navigation', 'rules', 'bug2', 'Bug2 (m-line), no learning'),
    # -- learning: the learners on the map rule base, on the maze critic; nothing re-tuned for
    # the map, so every learner had the same tuning budget
    Condition('uhlm_memory', 'learning', 'uhlm', 'map',
              'uhlm with the map memory: each episode\'s map starts from the obstacle points '
              'of earlier episodes (a departure from the paper)',
              dict(UHLM_PLACE, **{'map.memory': True}), MAZE_CRITIC),
    Condition('uhlm_map', 'learning', 'uhlm', 'map',
              'the same uhlm without the map memory (the ablation)',
              dict(UHLM_PLACE, **NO_MEMORY), MAZE_CRITIC),
    Condition('qlearning_map', 'learning', 'qlearning', 'map',
              'tabular Q-learning anchor (semi-MDP credit)', NO_MEMORY, MAZE_CRITIC),
    Condition('td_falcon_map', 'learning', 'td_falcon', 'map',
              'TD-FALCON anchor (fusion ART with TD values)',
              dict(TD_FALCON_PLACE, **NO_MEMORY), MAZE_CRITIC),
    Condition('rnn_rl_map', 'learning', 'rnn_rl', 'map',
              'RNN-RL, the default learner, as make run runs it (its defaults, the paper\'s '
              'award)'),
) + tuple(
    # -- sample_efficiency: every learner with its defaults and the paper's award, (a) in
    # charge (rules: none) and (b) in the paper's hybrid (rules: simple; the paper study's
    # mlp_art_rl_1, qlearning_simple and random_simple are its literal, tabular and floor rows)
    Condition('%s_%s' % (name, setting), 'sample_efficiency', learner, rules,
              '%s, %s' % (label, where), dict(params))
    for setting, rules, where in (('agent', 'none', 'in charge of every step'),
                                  ('simple', 'simple', 'in the paper\'s hybrid'))
    for name, learner, label, params in (
        ('mlp_art_rl', 'mlp_art_rl', 'MLP-ART-RL as the paper gives it', {'iterations': 1}),
        ('uhlm', 'uhlm', 'uhlm, the UHLM-family learner (its defaults)', {}),
        # the candidate for a learner in charge: section IV's goal seeking kept inside the
        # learner as a prior its actor can override (a departure: in the paper it is a zone),
        # and exploration that decays slowly to a floor of 0.1; chosen on one_obstacle's tuning
        # seeds 100-101 (docs/results.md)
        ('uhlm_prior', 'uhlm', 'uhlm with the goal-seeking rule as a prior (rule_prior 0.3) '
         'and exploration decaying to 0.1', UHLM_PRIOR),
        ('rnn_rl', 'rnn_rl', 'RNN-RL', {}),
        ('td_falcon', 'td_falcon', 'TD-FALCON', {}),
        ('qlearning', 'qlearning', 'tabular Q-learning, one-step credit',
         {'semi_mdp': False}),
        ('random', 'random', 'a seeded random action', {}),
        ('sb3_dqn', 'sb3_dqn', 'Stable-Baselines3 DQN', {}),
        ('sb3_dqn_replay', 'sb3_dqn', 'Stable-Baselines3 DQN, replay ratio 1', DQN_REPLAY),
        ('sb3_dqn_tuned', 'sb3_dqn', 'Stable-Baselines3 DQN, tuned in charge on tuning seeds',
         DQN_TUNED),
        ('sb3_ppo', 'sb3_ppo', 'Stable-Baselines3 PPO', {}),
        ('sb3_ppo_tuned', 'sb3_ppo', 'Stable-Baselines3 PPO, tuned in charge on tuning seeds',
         PPO_TUNED))
    if (name, setting) not in _PAPER_ROWS
) + tuple(
    # -- sample_efficiency on the aligned award (a departure: AWARDS), in charge: each learner
    # tuned again on that award, on the same grid, seeds and budget
    Condition('%s_aligned_agent' % name, 'sample_efficiency', learner, 'none',
              '%s, in charge of every step' % label, dict(params),
              dict(ALIGNED_AWARD))
    for name, learner, label, params in (
        ('uhlm_prior', 'uhlm', 'uhlm with the goal-seeking prior, tuned on the aligned award',
         UHLM_ALIGNED),
        ('sb3_dqn', 'sb3_dqn', 'Stable-Baselines3 DQN, tuned on the aligned award', DQN_ALIGNED),
        ('sb3_ppo', 'sb3_ppo', 'Stable-Baselines3 PPO, tuned on the aligned award', PPO_ALIGNED))
)
CONDITIONS = {c.name: c for c in _CONDITIONS}
if len(CONDITIONS) != len(_CONDITIONS):
    raise ValueError('two conditions share a name')
# The sample-efficiency study's rows, in its tables' order (its setting-(b) literal row is the
# paper study's mlp_art_rl_1).
ALIGNED_CONDITIONS = tuple(c.name for c in _CONDITIONS if c.critic == ALIGNED_AWARD)
EFFICIENCY_LEARNERS = ('mlp_art_rl', 'uhlm', 'uhlm_prior', 'rnn_rl', 'td_falcon', 'qlearning',
                       'random', 'sb3_dqn', 'sb3_dqn_replay', 'sb3_dqn_tuned', 'sb3_ppo',
                       'sb3_ppo_tuned')

STUDIES = {s.name: s for s in (
    Study('paper', 'the paper\'s literal model and its comparisons (rules: simple)',
          tuple(c.name for c in _CONDITIONS if c.study == 'paper'), ALL_SHIPPED,
          (('mlp_art_rl_1', 'mlp_1', 'success', True),
           ('mlp_art_rl_1', 'rules_simple', 'success', True),
           ('mlp_art_rl_1', 'random_simple', 'success', True),
           ('mlp_art_rl_1', 'qlearning_simple', 'success', True))),
    Study('navigation', 'the rule bases alone and Bug2',
          ('rules_simple', 'rules_boundary', 'rules_map', 'bug2'), ALL_SHIPPED,
          (('rules_map', 'rules_boundary', 'success', True),
           ('rules_map', 'rules_boundary', 'steps', False),
           ('rules_map', 'bug2', 'success', True))),
    Study('learning', 'the learners on the map rule base, and the map memory against its '
          'ablation (the headline)',
          ('rules_map', 'uhlm_memory', 'uhlm_map', 'qlearning_map', 'td_falcon_map',
           'rnn_rl_map', 'bug2'), HELD_OUT_WORLDS,
          (('uhlm_memory', 'rules_map', 'success', True),
           ('uhlm_memory', 'rules_map', 'steps', False),
           ('uhlm_memory', 'rules_map', 'path_ratio', False),
           ('uhlm_memory', 'uhlm_map', 'steps', False),
           ('uhlm_memory', 'qlearning_map', 'steps', False),
           ('uhlm_memory', 'td_falcon_map', 'steps', False),
           ('uhlm_memory', 'bug2', 'success', True),
           ('uhlm_map', 'rules_map', 'steps', False),
           ('qlearning_map', 'rules_map', 'steps', False),
           ('td_falcon_map', 'rules_map', 'steps', False),
           ('rnn_rl_map', 'rules_map', 'steps', False))),
    Study('sample_efficiency', 'every learner and deep RL on one budget of environment steps, '
          'in charge (rules: none) and in the paper\'s hybrid (rules: simple)',
          tuple(efficiency_condition(n, s) for s in ('agent', 'simple')
                for n in EFFICIENCY_LEARNERS) + ALIGNED_CONDITIONS,
          ('one_obstacle', 'multi_obstacle', 'cluttered'),
          tuple((efficiency_condition(a, s), efficiency_condition(b, s), m, hi)
                for s in ('agent', 'simple')
                for a, b in (('uhlm_prior', 'sb3_dqn_tuned'), ('uhlm_prior', 'sb3_ppo_tuned'),
                             ('sb3_ppo_tuned', 'sb3_dqn_tuned'), ('uhlm_prior', 'sb3_dqn'),
                             ('uhlm_prior', 'sb3_dqn_replay'),
                             ('uhlm_prior', 'sb3_ppo'), ('uhlm_prior', 'uhlm'),
                             ('uhlm_prior', 'qlearning'), ('qlearning', 'sb3_dqn_replay'),
                             ('uhlm', 'sb3_dqn'), ('uhlm', 'sb3_dqn_replay'),
                             ('rnn_rl', 'sb3_dqn_replay'), ('uhlm', 'random'),
                             ('mlp_art_rl', 'random'), ('sb3_dqn_replay', 'sb3_dqn'),
                             ('sb3_dqn_replay', 'sb3_ppo'))
                for m, hi in (('steps_to_90', False), ('success_final', True))) + tuple(
              (a, b, m, hi)
              for a, b in (('uhlm_prior_aligned_agent', 'sb3_dqn_aligned_agent'),
                           ('uhlm_prior_aligned_agent', 'sb3_ppo_aligned_agent'),
                           ('sb3_dqn_aligned_agent', 'sb3_ppo_aligned_agent'),
                           ('uhlm_prior_aligned_agent', 'uhlm_prior_agent'))
              for m, hi in (('steps_to_90', False), ('success_final', True))),
          budget=200000, held_out=('u_trap', 'double_u', 'maze')),
)}
DEFAULT_STUDY = 'learning'


def study_of(conditions):
    """The pairs of every study whose conditions are swept (a sweep may mix studies)."""
    pairs = []
    for s in STUDIES.values():
        pairs += [p for p in s.pairs if p[0] in conditions and p[1] in conditions
                  and p not in pairs]
    return tuple(pairs)


def describe():
    """The registry as text: each study, its worlds, its conditions with their settings."""
    lines = []
    for s in STUDIES.values():
        lines.append('%s%s: %s' % (s.name, ' (default)' if s.name == DEFAULT_STUDY else '',
                                   s.label))
        lines.append('  worlds: %s' % ', '.join(s.worlds))
        for name in s.conditions:
            c = CONDITIONS[name]
            extra = ', '.join('%s=%s' % kv for kv in sorted(c.params.items()))
            critic = ', '.join('%s=%s' % kv for kv in sorted(c.critic.items()))
            lines.append('  %-16s %s, rules %s%s%s' % (
                name, c.learner, c.rules, '; ' + extra if extra else '',
                '; critic ' + critic if critic else ''))
            lines.append('  %-16s %s' % ('', c.label))
    return '\n'.join(lines)


__all__ = ['ALIGNED_AWARD', 'AWARDS', 'CONDITIONS', 'Condition', 'DEFAULT_STUDY', 'DQN_TUNED',
           'HELD_OUT_FILES', 'HELD_OUT_WORLDS', 'MAZE_CRITIC', 'PPO_TUNED', 'STUDIES', 'Study',
           'check_condition', 'describe', 'study_of']
