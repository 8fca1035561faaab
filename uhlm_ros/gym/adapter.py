"""Run any of the project's learners through the Gymnasium loop of ``UHLMNav-v0``.

The adapter plays the learning half of :class:`~uhlm_ros.navigation.agent.Agent` on the
Gymnasium side: in the model zone it asks the learner for its outputs, picks the action
(argmax, or with ``epsilon`` a seeded random one: :func:`~uhlm_ros.navigation.actions.
select_action`), and when the step returns it teaches the learner the award of that decision's
own period (``info['award']['decision']``) when the action was carried out
(``info['accepted']``; a rule base may refuse a learner's choice), the same record and award the
Agent pairs by stamp.
A learner without a model (``rules``) seeks the goal there, as the Agent does (Bug2 is a rule
base, ``rules='bug2'`` with ``control='hybrid'``: it never asks the learner). At the terminal
observation the learner is still asked when it lies in the model zone (a Q-learner completes
its update from it), and its answer is dropped, as the headless runner does.

With ``control='hybrid'`` and the same seed a run gives the headless runner's episodes exactly
(``test/test_gym_adapter.py``).
"""
import time

import numpy as np

from uhlm_ros.navigation.actions import select_action
from uhlm_ros.navigation.policy import goal_seek_action
from uhlm_ros.params import check_values, controller_params, make_learner


def _award(value):
    """An award as the Agent hands it on: the paper's -1/0/+1 as integers."""
    value = float(value)
    return int(value) if value.is_integer() else value


def build_learner(name, seed=0, **controller):
    """The learner ``name`` as the controller node (and so the headless runner) builds it, with
    controller parameter overrides (:func:`uhlm_ros.params.make_learner`)."""
    values = dict(controller, learner=name, seed=seed)
    return make_learner(check_values(controller_params(name), values))


class LearnerAgent:
    """A project learner as a Gymnasium agent of ``UHLMNav-v0`` (features, discrete actions)."""

    def __init__(self, learner, policy, epsilon=0.0, seed=None):
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError('epsilon must be in [0, 1], got %r' % (epsilon,))
        self.learner = learner
        self.policy = policy
        self.epsilon = float(epsilon)
        self.rng = np.random.default_rng(seed)
        self._record = None
        self.created = 0

    def act(self, obs, info, env=None):
        """The action for a model-zone observation (the Agent's choice for its learner). A
        learner without outputs abstains (``env.abstain()``): the Agent's own rule acts. The
        learner first hears which decision this is and the rule base's own action for it
        (``info['decision_kind']``, ``info['rule_action']``), as the Agent tells it before
        ``predict``."""
        kind = info.get('decision_kind')
        if kind is not None:
            self.learner.note_decision(kind, int(info['rule_action']))
        y = self.learner.predict(obs)
        if y is None:
            self._record = None
            if env is not None:
                env.abstain()
            return int(goal_seek_action(info['target_bearing'], self.policy))
        y = np.asarray(y, dtype=float)
        self._record = (obs, y) if self.learner.learns else None
        return int(select_action(y, self.epsilon, self.rng))

    def learn(self, info):
        """Teach the award of the last decision's own period (if it was judged), then hand the
        awards of the periods after it (rules, goal seeking, a turn's later periods) to the
        learner's ``award_only``, in the Agent's order."""
        record, self._record = self._record, None
        award = info['award']
        step = None
        if award['judged']:
            if record is not None and info['accepted']:
                x, y = record
                step = self.learner.learn(x, _award(award['decision']), y)
                if step is not None and step.created:
                    self.created += 1
            else:
                self._award_only(award['decision'])
        for value in award['rest']:
            self._award_only(value)
        return step

    def _award_only(self, value):
        """An award of a step without a record (what Agent.apply_award does with it)."""
        if self.learner.learns:
            self.learner.award_only(_award(value))

    def drop(self):
        """Forget the last decision (its award can never come)."""
        self._record = None

    def end_episode(self):
        self._record = None
        self.learner.end_episode()


def run_learner(env, learner, episodes, seed=None, epsilon=0.0, progress=None):
    """Run ``episodes`` episodes of ``learner`` on ``env`` (reset with ``seed`` first); return
    the per-episode rows (``episodes.csv`` columns of the run folder) and the learner."""
    base = env.unwrapped
    if base.options['observation'] != 'features' or base.options['action'] != 'discrete':
        raise ValueError("the project's learners need observation='features' and "
                         "action='discrete'")
    if episodes < 1:
        raise ValueError('episodes must be >= 1')
    agent = LearnerAgent(learner, base.agent_config.policy, epsilon=epsilon, seed=seed)
    rows = []
    for e in range(episodes):
        wall0 = time.perf_counter()
        obs, info = env.reset(seed=seed) if e == 0 else env.reset()
        agent.created = 0
        agent.learn(info)            # awards of rule periods before the first decision
        while info['outcome'] is None:    # (an episode can end inside reset)
            action = agent.act(obs, info, base)
            obs, _, _, _, info = env.step(action)
            agent.learn(info)
        if info['model_zone']:
            agent.act(obs, info)             # asked at the terminal observation; dropped
            agent.drop()
        agent.end_episode()          # once per episode, after it, as the headless runner
        row = dict(info['episode_row'], clusters_created=agent.created,
                   clusters_total=int(learner.n_clusters),
                   wall_time=time.perf_counter() - wall0)
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows, learner
