"""The actor-critics' maze options: trials of the other side only where a situation's outcomes
were bad, a credit margin, the goal weight of the situation vector; the maze critic."""
import numpy as np
import pytest

from uhlm_ros import learners
from uhlm_ros.experiments.registry import CONDITIONS, MAZE_CRITIC

RULE, OTHER = 2, 1       # at a hit: RIGHT is the rule's side here, LEFT the other one
MAZE = dict(decisions='hit', rule_prior=0.3, try_alternatives=1, value_init='first',
            gamma=0.999, replay=False, exploration=0.0, iterations=5, returns='episode',
            trial_when='bad', bad_value=0.0, credit_margin=40.0, goal_weight=3.0)


def _x(v=0.5, bearing=0.6):
    x = np.full(15, v)
    x[13] = bearing
    return x


def _episode(lr, x, outcome, explore=True, place=None):
    """One episode with one hit decision at x (and at ``place`` = (pose, goal) if given);
    ``outcome(side)`` is the episode's return after it (the awards of the rest of the
    episode). Returns the side taken."""
    lr.explore = explore
    lr.note_decision('hit', RULE)
    if place is not None:
        lr.note_place(*place)
    y = lr.predict(x)
    a = int(np.argmax(y))
    lr.learn(x, 0.0, y)
    for r in outcome(a):
        lr.award_only(r)
    lr.end_episode()
    return a


def _dead_end(a):
    """The rule's side runs into a dead end and times out (240 steps of -1); the other side
    reaches the goal after 100 steps (-1 each, then the goal award)."""
    return [-1.0] * 240 if a == RULE else [-1.0] * 99 + [240.0 - 1.0]


def _rule_is_right(a):
    return [-1.0] * 99 + [239.0] if a == RULE else [-1.0] * 240


def test_trial_only_where_the_outcomes_were_bad():
    lr = learners.make('uhlm', seed=0, **MAZE)
    x = _x()
    assert _episode(lr, x, _rule_is_right) == RULE       # new situation: the rule
    assert lr.values_[0] > 0.0
    sides = [_episode(lr, x, _rule_is_right) for _ in range(5)]
    assert sides == [RULE] * 5                            # good outcomes: nothing is tried
    assert lr.tries_[0, OTHER] == 0
    # the same with trial_when='always' tries the other side once
    lr = learners.make('uhlm', seed=0, **dict(MAZE, trial_when='always'))
    sides = [_episode(lr, x, _rule_is_right) for _ in range(4)]
    assert sides.count(OTHER) == 1


def test_learns_the_other_side_at_a_dead_end_and_beats_its_frozen_self():
    x = _x()
    frozen = learners.make('uhlm', seed=0, **MAZE)
    frozen_sides = [_episode(frozen, x, _dead_end, explore=False) for _ in range(10)]
    assert frozen_sides == [RULE] * 10                    # the rule prior, never learning
    lr = learners.make('uhlm', seed=0, **MAZE)
    sides = [_episode(lr, x, _dead_end) for _ in range(10)]
    assert sides[0] == RULE and sides[1] == OTHER         # failed once: the other side is tried
    assert sides[-5:] == [OTHER] * 5                      # and kept
    # greedy (frozen now) it keeps the learned side
    assert _episode(lr, x, _dead_end, explore=False) == OTHER

    def ret(side_list):
        return sum(sum(_dead_end(a)) for a in side_list)
    assert ret(sides) > ret(frozen_sides)


def test_credit_margin_keeps_noise_from_the_actor_and_credits_the_executed_unit():
    lr = learners.make('uhlm', seed=0, **dict(MAZE, trial_when='always', try_alternatives=0))
    x = _x()
    _episode(lr, x, lambda a: [-100.0])                   # V = -100 (first return, no credit)
    w = [m.copy() for m in lr.mlp_.weights_]
    _episode(lr, x, lambda a: [-120.0])                   # delta = -20: within the margin
    assert all(np.array_equal(a, b) for a, b in zip(w, lr.mlp_.weights_))
    y0 = lr.mlp_._forward(2.0 * x - 1.0)[-1].copy()
    assert _episode(lr, x, lambda a: [+200.0]) == RULE    # delta > 40: EBP on the rule's unit
    y1 = lr.mlp_._forward(2.0 * x - 1.0)[-1]
    assert y1[RULE] > y0[RULE]
    moved = np.abs(y1 - y0)
    assert moved[RULE] == moved.max()
    # and a large negative delta repels the executed unit
    y0 = y1.copy()
    _episode(lr, x, lambda a: [-500.0])
    y2 = lr.mlp_._forward(2.0 * x - 1.0)[-1]
    assert y2[RULE] < y0[RULE]


def test_goal_weight_separates_places_with_alike_readings():
    a, b = _x(bearing=0.5), _x(bearing=0.7)      # the same sectors, goal bearing 0.2 apart
    for weight, clusters in ((1.0, 1), (3.0, 2)):
        lr = learners.make('uhlm', seed=0, **dict(MAZE, goal_weight=weight, vigilance=0.3))
        for x in (a, b):
            _episode(lr, x, _rule_is_right)
        assert lr.n_clusters == clusters


def test_defaults_are_the_earlier_learner():
    lr = learners.make('uhlm')
    p = lr.get_params()
    assert (p['trial_when'], p['bad_value'], p['credit_margin'], p['goal_weight']) == \
        ('always', 0.0, 0.0, 1.0)


def test_maze_conditions_and_critic():
    c = CONDITIONS['uhlm_map']
    assert c.learner == 'uhlm' and c.critic == MAZE_CRITIC and c.rules == 'map'
    assert c.params['decisions'] == 'hit' and c.params['trial_when'] == 'bad'
    assert MAZE_CRITIC['goal_award'] > 0 and MAZE_CRITIC['step_cost'] == 1.0
    assert c.params['map.memory'] is False        # the map alone: the memory's ablation
    own = lambda cond: {k: v for k, v in cond.params.items() if k != 'map.memory'}  # noqa: E731
    learners.make('uhlm', **own(c))     # a valid parameter set of the learner itself
    learners.make('qlearning', **own(CONDITIONS['qlearning_map']))


def test_save_load_round_trip_keeps_the_maze_state(tmp_path):
    lr = learners.make('uhlm', seed=0, **MAZE)
    x = _x()
    for _ in range(3):
        _episode(lr, x, _dead_end)
    lr.save(tmp_path / 'm.npz')
    back = learners.load(tmp_path / 'm.npz')
    assert back.get_params() == lr.get_params()
    np.testing.assert_array_equal(back.values_, lr.values_)
    np.testing.assert_array_equal(back.tries_, lr.tries_)
    for learner in (lr, back):
        learner.explore = False
    assert _episode(back, x, _dead_end, explore=False) == \
        _episode(lr, x, _dead_end, explore=False)


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_maze_parameters_are_checked(name):
    for bad in (dict(trial_when='sometimes'), dict(credit_margin=-1.0),
                dict(goal_weight=-0.5), dict(bad_value=float('nan')),
                dict(goal_weight=float('inf')), dict(trials_per_episode=-1)):
        with pytest.raises(ValueError):
            learners.make(name, **bad)


def test_one_trial_per_episode():
    lr = learners.make('uhlm', seed=0, **dict(MAZE, trials_per_episode=1, goal_weight=10.0))
    xs = [_x(bearing=b) for b in (0.1, 0.5, 0.9)]       # three places, all dead ends

    def episode():
        taken = []
        for x in xs:
            lr.note_decision('hit', RULE)
            y = lr.predict(x)
            taken.append(int(np.argmax(y)))
            lr.learn(x, 0.0, y)
        for r in [-1.0] * 240:
            lr.award_only(r)
        lr.end_episode()
        return taken
    assert episode() == [RULE] * 3
    assert lr.n_clusters == 3
    assert episode().count(OTHER) == 1          # three bad situations, one trial
    unlimited = learners.make('uhlm', seed=0, **dict(MAZE, goal_weight=10.0))
    lr = unlimited
    episode()
    assert episode().count(OTHER) == 3


def test_a_fresh_maze_learner_follows_the_rule_at_every_hit():
    rng = np.random.default_rng(0)
    for seed in range(100, 110):
        lr = learners.make('uhlm', seed=seed, **MAZE)
        lr.explore = False
        for _ in range(100):
            rule = int(rng.integers(1, 3))
            lr.note_decision('hit', rule)
            assert int(np.argmax(lr.predict(rng.random(15)))) == rule
    # the 9b prior (0.1) does not hold the fresh actor: it overrides the rule somewhere
    overrides = 0
    for seed in range(100, 110):
        lr = learners.make('uhlm', seed=seed, **dict(MAZE, rule_prior=0.1))
        for _ in range(100):
            rule = int(rng.integers(1, 3))
            lr.note_decision('hit', rule)
            overrides += int(np.argmax(lr.predict(rng.random(15)))) != rule
    assert overrides > 0
