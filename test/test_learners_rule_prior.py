"""The actor-critics' model-zone options: which decisions they take, the rule prior,
count-based trials of the alternatives, the first return as a new cluster's value; the agent's
note of the decision and the rule's own action."""
import numpy as np
import pytest

from uhlm_ros import learners
from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.navigation.actions import Action


def _x(v=0.5):
    x = np.full(15, v)
    x[13] = 0.6
    return x


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_decisions_leave_the_other_kind_to_the_rules(name):
    lr = learners.make(name, seed=0, decisions='hit', exploration=0.0)
    lr.note_decision('band', 0)
    assert lr.predict(_x()) is None
    lr.note_decision('hit', 1)
    assert lr.predict(_x()) is not None
    lr = learners.make(name, seed=0, decisions='band', exploration=0.0)
    lr.note_decision('hit', 1)
    assert lr.predict(_x()) is None
    assert lr.predict(_x()) is not None       # no note (the simple base of old): it acts


def test_rule_prior_makes_a_fresh_learner_follow_the_rule():
    xs = [_x(v) for v in np.linspace(0.0, 1.0, 7)]
    lr = learners.make('uhlm', seed=3, exploration=0.0, rule_prior=0.2)
    for default in (0, 1, 2):
        for x in xs:
            lr.note_decision('band', default)
            assert int(np.argmax(lr.predict(x))) == default
    # without the prior the fresh actor's own (arbitrary) argmax differs from some rule action
    bare = learners.make('uhlm', seed=3, exploration=0.0)
    picks = {int(np.argmax(bare.predict(x))) for x in xs}
    assert not {0, 1, 2} <= picks


def test_count_based_trial_takes_the_untried_side_once():
    lr = learners.make('uhlm', seed=0, exploration=0.0, rule_prior=0.5, try_alternatives=1,
                       vigilance=0.5, decisions='hit')
    x = _x()
    lr.note_decision('hit', 1)
    y = lr.predict(x)                     # a new situation: the rule's side
    assert int(np.argmax(y)) == 1
    lr.learn(x, -1.0, y)
    lr.end_episode()
    lr.note_decision('hit', 1)
    y = lr.predict(x)                     # recognised, rule's side tried once: the other side
    assert int(np.argmax(y)) == 2
    lr.learn(x, -1.0, y)
    lr.end_episode()
    assert list(lr.tries_[0][:3]) == [0, 1, 1]
    lr.note_decision('hit', 1)
    y = lr.predict(x)                     # both tried: no more trials, the prior decides
    assert int(np.argmax(y)) == 1
    lr.explore = False                    # frozen: no trial either
    lr2 = learners.make('uhlm', seed=0, exploration=0.0, rule_prior=0.5, try_alternatives=1,
                        vigilance=0.5)
    lr2.note_decision('hit', 1)
    lr2.learn(x, -1.0, lr2.predict(x))
    lr2.end_episode()
    lr2.explore = False
    lr2.note_decision('hit', 1)
    assert int(np.argmax(lr2.predict(x))) == 1


def test_first_return_initialises_the_value_without_actor_credit():
    lr = learners.make('uhlm', seed=0, exploration=0.0, value_init='first', vigilance=0.01,
                       value_rate=0.5, replay=False, gamma=0.5)
    x = _x()
    w = [m.copy() for m in lr.mlp_.weights_]
    y = lr.predict(x)
    lr.learn(x, -3.0, y)
    lr.award_only(-2.0)
    lr.end_episode()
    assert lr.values_[0] == pytest.approx(-3.0 - 0.5 * 2.0)
    assert all(np.array_equal(a, b) for a, b in zip(w, lr.mlp_.weights_))
    y = lr.predict(x)
    lr.learn(x, -1.0, y)
    lr.end_episode()
    # delta = -1 - (-4) = 3 > 0: V += 0.5 * 3, and the executed unit is attracted
    assert lr.values_[0] == pytest.approx(-2.5)
    assert not all(np.array_equal(a, b) for a, b in zip(w, lr.mlp_.weights_))


def test_counts_round_trip_through_the_file(tmp_path):
    lr = learners.make('uhlm', seed=0, exploration=0.0, try_alternatives=1, rule_prior=0.5)
    x = _x()
    for _ in range(2):
        lr.note_decision('hit', 1)
        lr.learn(x, -1.0, lr.predict(x))
        lr.end_episode()
    lr.save(tmp_path / 'l.npz')
    back = learners.load(tmp_path / 'l.npz')
    np.testing.assert_array_equal(back.tries_, lr.tries_)
    np.testing.assert_array_equal(back.visits_, lr.visits_)
    assert back.get_params() == lr.get_params()


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_new_parameters_are_checked(name):
    for bad in (dict(decisions='sometimes'), dict(rule_prior=-1.0), dict(try_alternatives=-1),
                dict(value_init='optimistic'), dict(rule_prior=float('nan'))):
        with pytest.raises(ValueError):
            learners.make(name, **bad)


class _Notes(learners.Learner):
    """Takes the rule base's own action at every decision and writes the notes down."""

    learns = False

    def __init__(self):
        self.notes = []

    def note_decision(self, kind, default):
        self.notes.append((kind, default))

    def predict(self, x):
        y = np.zeros(4)
        y[int(self.notes[-1][1])] = 1.0
        return y


def test_fixed_rule_choices_are_the_rules_condition_exactly():
    # the boundary rule base, where the side at a hit point is the rules' to choose
    cfg = RunConfig(world='u_trap', episodes=2, seed=1, learner='rules',
                    controller={'rules': 'boundary'})
    rules, _ = run_headless(cfg)
    notes = _Notes()
    fixed, _ = run_headless(cfg, learner=notes)
    assert [(e.steps, round(e.path_length, 9)) for e in rules.episodes] == \
        [(e.steps, round(e.path_length, 9)) for e in fixed.episodes]
    kinds = {k for k, _ in notes.notes}
    assert kinds == {'hit', 'band'}
    assert all(d in (Action.LEFT, Action.RIGHT) for k, d in notes.notes if k == 'hit')


def test_episode_returns_credit_every_later_award_by_hand():
    lr = learners.make('uhlm', seed=0, exploration=0.0, returns='episode', vigilance=0.01,
                       value_rate=1.0, replay=False, gamma=0.5)
    xa, xb = np.zeros(15), np.full(15, 0.6)
    lr.learn(xa, 1.0, lr.predict(xa))
    lr.award_only(2.0)
    lr.learn(xb, -1.0, lr.predict(xb))
    lr.award_only(4.0)
    assert lr.values_[0] == 0.0           # nothing is completed before the episode ends
    lr.end_episode()
    # A: 1 + 0.5 * 2 + 0.25 * (-1) + 0.125 * 4 = 2.25; B: -1 + 0.5 * 4 = 1
    np.testing.assert_allclose(lr.values_[:2], [2.25, 1.0])
    with pytest.raises(ValueError):
        learners.make('uhlm', returns='lambda')


def test_a_hit_just_after_a_leave_is_not_the_learners():
    import math
    from uhlm_ros.navigation.agent import Agent, AgentConfig, MODEL
    from uhlm_ros.navigation.boundary import LEFT_SIDE
    ranges = [3.0] * 12
    ranges[6] = 0.5                        # blocked ahead: a hit
    scan = (ranges, -math.pi, math.pi / 6, 0.05, 5.0)
    pose, goal = (0.0, 0.0, 0.0), (5.0, 0.3)
    notes = _Notes()
    agent = Agent(notes, AgentConfig(rules='boundary'))
    agent.decide(1, *scan, pose, goal)
    assert [k for k, _ in notes.notes] == ['hit']
    notes2 = _Notes()
    agent = Agent(notes2, AgentConfig(rules='boundary'))
    agent.follower.last_leave, agent.follower.last_side = (0.2, 0.0), LEFT_SIDE
    d = agent.decide(1, *scan, pose, goal)
    assert notes2.notes == [] and d.mode != MODEL
    assert agent.follower.side == LEFT_SIDE


@pytest.mark.parametrize('grid,critic,names', [
    ('LEARNER_GRID', {'visibility': 'off'}, {'uhlm', 'rnn_rl', 'qlearning', 'td_falcon'}),
    ('PLACE_GRID', {'visibility': 'off', 'step_cost': 1.0, 'goal_award': 240.0},
     {'uhlm', 'qlearning', 'td_falcon'})])
def test_tuning_ranks_by_success_then_steps_and_has_equal_budgets(grid, critic, names):
    from uhlm_ros.experiments import tune
    rows = [dict(success=0.9, steps=100.0), dict(success=1.0, steps=130.0),
            dict(success=1.0, steps=120.0)]
    assert [r['steps'] for r in sorted(rows, key=tune.rank_key)] == [120.0, 130.0, 100.0]
    counts = {}
    for name, _, cr in getattr(tune, grid):
        counts[name] = counts.get(name, 0) + 1
        assert cr == critic
    assert set(counts.values()) == {tune.BUDGET}
    assert names == set(counts)


def test_the_learning_study_parameters_are_a_candidate_of_the_place_grid():
    from uhlm_ros.experiments import tune
    from uhlm_ros.experiments.registry import CONDITIONS
    grid = [(n, {k: v for k, v in c.items() if k != 'rules'}) for n, c, _ in tune.PLACE_GRID]
    for name in ('uhlm_map', 'qlearning_map', 'td_falcon_map'):
        cond = CONDITIONS[name]
        # the map memory is the map's, not the learner's: the grid was the learners' alone
        own = {k: v for k, v in cond.params.items() if k != 'map.memory'}
        assert (cond.learner, own) in grid, name


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_defaults_ignore_the_note(name):
    """With their defaults the actor-critics act and learn as if no note came."""
    a = learners.make(name, seed=5)
    b = learners.make(name, seed=5)
    rng = np.random.default_rng(0)
    for i in range(60):
        x = rng.random(15)
        a.note_decision('hit' if i % 3 else 'band', int(rng.integers(3)))
        ya, yb = a.predict(x), b.predict(x)
        np.testing.assert_allclose(ya, yb, rtol=1e-12, atol=1e-15)
        award = float(rng.choice([-1.0, 1.0]))
        a.learn(x, award, ya)
        b.learn(x, award, yb)
        if i % 20 == 19:
            a.end_episode()
            b.end_episode()
    np.testing.assert_allclose(a.values_, b.values_, rtol=1e-12, atol=1e-15)
