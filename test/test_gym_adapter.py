"""The project's learners through the Gymnasium loop give the headless runner's episodes."""
import math

import gymnasium as gym
import numpy as np
import pytest

from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import build_learner, run_learner
from uhlm_ros.learners.base import Learner
from uhlm_ros.learners.wrappers import LearnerWrapper

KEYS = ('outcome', 'steps', 'path_length', 'straight_line', 'collisions', 'turns',
        'awards_pos', 'awards_neg', 'clusters_created', 'clusters_total')


# The last four use note_decision (the Agent names the decision, 'hit' or 'band', and the rule
# base's own action before predict): decisions, try_alternatives and rule_prior read it.
@pytest.mark.parametrize('learner,controller,hyper', [
    ('mlp_art_rl', {}, {}), ('qlearning', {}, {}), ('random', {}, {}), ('rules', {}, {}),
    ('mlp_art_rl', dict(epsilon=0.2), {}),
    ('mlp_art_rl', dict(rules='simple'), {}),
    ('rnn_rl', {}, {}), ('uhlm', {}, dict(decisions='hit')),
    ('uhlm', {}, dict(try_alternatives=1)),
    ('rnn_rl', {}, dict(decisions='band', rule_prior=0.05))])
def test_adapter_equals_headless_runner(learner, controller, hyper):
    config = RunConfig(world='one_obstacle', episodes=3, seed=4, learner=learner,
                       controller=dict(controller, **hyper), sim=dict(episode_timeout=60.0))
    rec, head = run_headless(config)
    epsilon = controller.get('epsilon', 0.0)
    options = {k: v for k, v in controller.items() if k != 'epsilon'}   # the Agent's
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0, **options)
    rows, through_gym = run_learner(env, build_learner(learner, seed=4, **hyper), 3, seed=4,
                                    epsilon=epsilon)
    assert [[r[k] for k in KEYS] for r in rows] == \
        [[getattr(e, k) for k in KEYS] for e in rec.episodes]
    assert through_gym.n_clusters == head.n_clusters
    if learner == 'qlearning':
        assert through_gym.q_.tolist() == head.q_.tolist() and head.updates_ > 0


def test_adapter_learns_in_agent_control_too():
    """With control='agent' the learner decides every step (no rules): MLP-ART-RL creates
    clusters from the very first steps."""
    env = gym.make('UHLMNav-v0', episode_timeout=20.0)
    rows, learner = run_learner(env, build_learner('mlp_art_rl', seed=0), 2, seed=0)
    assert len(rows) == 2 and learner.n_clusters > 0
    assert all(r['steps'] == 40 or r['outcome'] == 'goal' for r in rows)
    assert all(math.isfinite(r['wall_time']) for r in rows)


def test_adapter_refuses_spaces_learners_cannot_read():
    env = gym.make('UHLMNav-v0', observation='scan')
    with pytest.raises(ValueError, match="observation='features'"):
        run_learner(env, build_learner('rules'), 1)


@pytest.mark.parametrize('world', ['one_obstacle', 'u_trap'])
def test_bug2_rule_base_equals_headless_runner(world):
    """rules='bug2' decides every step and never asks the learner: through the gym's hybrid
    each episode runs inside reset(), with the headless runner's episodes."""
    config = RunConfig(world=world, episodes=2, seed=2, learner='rules',
                       controller={'rules': 'bug2'}, sim=dict(episode_timeout=60.0))
    rec, _ = run_headless(config)
    env = gym.make('UHLMNav-v0', world=world, episode_timeout=60.0, control='hybrid',
                   rules='bug2')
    rows, _ = run_learner(env, build_learner('rules', seed=2), 2, seed=2)
    assert [[r[k] for k in KEYS] for r in rows] == \
        [[getattr(e, k) for k in KEYS] for e in rec.episodes]
    assert sum(r['turns'] for r in rows) > 0


class Recording(Learner):
    """A learning learner that records what reaches it."""

    name = 'recording'
    learns = True

    def __init__(self):
        self.learned, self.only, self.calls = [], [], []

    def predict(self, x):
        self.calls.append('predict')
        return [1.0, 0.5, 0.2, 0.1]          # always keep

    def learn(self, x, award, y=None):
        self.calls.append('learn')
        self.learned.append(award)

    def award_only(self, award):
        self.calls.append('only')
        self.only.append(award)


def test_every_judged_award_reaches_the_learner_once():
    """In the hybrid, the decision's award goes to learn(), those of rule and goal-seeking
    periods to award_only(): together they are every award the critic gave."""
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0)
    learner = Recording()
    rows, _ = run_learner(env, learner, 2, seed=1)
    total = sum(r['awards_pos'] - r['awards_neg'] for r in rows)
    assert sum(learner.learned) + sum(learner.only) == total
    assert learner.learned and learner.only
    n_awards = sum(r['awards_pos'] + r['awards_neg'] for r in rows)
    nonzero = sum(1 for a in learner.learned + learner.only if a != 0)
    assert nonzero == n_awards
    assert learner.calls.count('learn') <= learner.calls.count('predict')


class Noting(LearnerWrapper):
    """Wraps a learner and logs every note_decision and predict that reaches it."""

    def __init__(self, inner):
        super().__init__(inner)
        self.log = []

    def note_decision(self, kind, default):
        self.log.append(('note', kind, int(default)))
        self.inner.note_decision(kind, default)

    def predict(self, x):
        y = self.inner.predict(x)
        self.log.append(('predict', tuple(float(v) for v in x),
                         None if y is None else int(np.argmax(y))))
        return y

    def learn(self, x, award, y=None):
        self.log.append(('learn', award))
        return self.inner.learn(x, award, y)

    def award_only(self, award):
        self.log.append(('only', award))
        self.inner.award_only(award)

    def end_episode(self):
        self.log.append(('end',))
        self.inner.end_episode()


@pytest.mark.parametrize('rules', ['boundary', 'simple'])
def test_learner_hears_the_same_decisions_as_under_the_headless_runner(rules):
    """The Agent's note_decision reaches the learner through the adapter: the same hints, the
    same inputs, the same choices and the same awards, call for call, on a fixed seed."""
    hyper = dict(decisions='hit', try_alternatives=1, rule_prior=0.05)
    config = RunConfig(world='one_obstacle', episodes=2, seed=3, learner='uhlm',
                       controller=dict(hyper, rules=rules), sim=dict(episode_timeout=60.0))
    head = Noting(build_learner('uhlm', seed=3, **hyper))
    run_headless(config, learner=head)
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0, rules=rules)
    through_gym = Noting(build_learner('uhlm', seed=3, **hyper))
    run_learner(env, through_gym, 2, seed=3)
    kinds = {e[1] for e in head.log if e[0] == 'note'}
    assert kinds == ({'hit', 'band'} if rules == 'boundary' else {'band'})
    assert any(e[0] == 'predict' and e[2] is None for e in head.log)   # 'band': not its own
    assert through_gym.log == head.log


def test_info_names_the_decision_and_the_rule_action():
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0)
    _, info = env.reset(seed=3)
    seen = set()
    while info['outcome'] is None:
        if info['model_zone']:
            assert info['decision_kind'] in ('hit', 'band') and 0 <= info['rule_action'] < 4
            seen.add(info['decision_kind'])
        else:
            assert info['decision_kind'] is None and info['rule_action'] == -1
        _, _, _, _, info = env.step(0)
    assert seen == {'hit', 'band'}


def test_sectors_are_the_agents_and_need_a_waiting_observation():
    env = gym.make('UHLMNav-v0', episode_timeout=1.0)
    base = env.unwrapped
    obs, _ = env.reset(seed=0)
    d = base.sectors()
    assert d.shape == (12,) and np.allclose(d[:12] / 6.0, obs[:12])   # features: d / range_max
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
    with pytest.raises(RuntimeError, match='no observation waits'):
        base.sectors()


@pytest.mark.parametrize('learner', ['rules', 'mlp_art_rl'])
def test_the_probe_costs_at_most_one_extra_decide_per_episode(learner, monkeypatch):
    """The probe guesses the last answer (an abstention too): for a learner that repeats its
    answer, such as ``rules``, which always abstains, the Gymnasium loop decides hardly more
    often than the headless runner (the guess is reset, 0, at each episode's start)."""
    from uhlm_ros.navigation import agent as agent_module
    calls = [0]
    decide = agent_module.Agent.decide

    def counting(self, *args):
        calls[0] += 1
        return decide(self, *args)

    monkeypatch.setattr(agent_module.Agent, 'decide', counting)
    rec, _ = run_headless(RunConfig(world='one_obstacle', episodes=3, seed=0, learner=learner,
                                    sim=dict(episode_timeout=60.0)))
    headless, calls[0] = calls[0], 0
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0)
    rows, _ = run_learner(env, build_learner(learner, seed=0), 3, seed=0)
    assert [r['steps'] for r in rows] == [e.steps for e in rec.episodes]
    if learner == 'rules':
        assert headless <= calls[0] <= headless + 3
    else:
        assert calls[0] >= headless      # a changed argmax costs a second decide
