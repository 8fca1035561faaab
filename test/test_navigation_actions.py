"""The four actions, their Twist and multi-period turns."""
import math

import numpy as np
import pytest

from uhlm_ros.navigation.actions import (Action, select_action, TurnExecutor, TwistLimits)


def test_argmax_and_ties():
    assert select_action([0.1, 0.9, 0.2, 0.3]) is Action.LEFT
    assert select_action([0.5, 0.5, 0.5, 0.5]) is Action.KEEP


def test_exploration_is_seeded_and_uniform():
    rng = np.random.default_rng(3)
    picks = [select_action([1, 0, 0, 0], epsilon=1.0, rng=rng) for _ in range(400)]
    counts = np.bincount(picks, minlength=4)
    assert counts.min() > 60
    rng1, rng2 = np.random.default_rng(5), np.random.default_rng(5)
    a = [select_action([1, 0, 0, 0], 0.5, rng1) for _ in range(50)]
    b = [select_action([1, 0, 0, 0], 0.5, rng2) for _ in range(50)]
    assert a == b


def test_bad_outputs_raise():
    with pytest.raises(ValueError):
        select_action([0.1, math.nan, 0.2, 0.3])
    with pytest.raises(ValueError):
        select_action([0.1, 0.2])


def test_turns_fit_one_period_by_default():
    ex = TurnExecutor(TwistLimits(linear_speed=0.5, max_angular=2 * math.pi, control_period=0.5))
    assert ex.start(Action.KEEP) == (0.5, 0.0)
    lin, ang = ex.start(Action.LEFT)
    assert lin == 0.5 and ang * 0.5 == pytest.approx(math.radians(30))
    lin, ang = ex.start(Action.RIGHT)
    assert ang * 0.5 == pytest.approx(-math.radians(30))
    lin, ang = ex.start(Action.BACK)
    assert lin == 0.0 and ang * 0.5 == pytest.approx(math.pi)
    assert not ex.busy


def test_back_turn_spans_periods_under_a_tight_limit():
    ex = TurnExecutor(TwistLimits(max_angular=1.0, control_period=0.5))
    total = ex.start(Action.BACK)[1] * 0.5
    periods = 1
    while ex.busy:
        lin, ang = ex.next()
        assert lin == 0.0 and abs(ang) <= 1.0
        total += ang * 0.5
        periods += 1
    assert total == pytest.approx(math.pi)
    assert periods == math.ceil(math.pi / 0.5)


def test_limits_validate():
    with pytest.raises(ValueError):
        TwistLimits(control_period=0.0)
