"""Hybrid policy zones and rules."""
import math

import numpy as np
import pytest

from uhlm_ros.navigation.actions import Action
from uhlm_ros.navigation.policy import (choose_mode, GOAL_SEEK, goal_seek_action, MODEL,
                                        PolicyConfig, RULE, rule_action)

CFG = PolicyConfig(obstacle_near=0.7, obstacle_far=1.8, target_far=2.0)


def free(d=6.0):
    return np.full(12, d)


def test_zones():
    assert choose_mode(free(), 10.0, CFG) == GOAL_SEEK
    assert choose_mode(free(), 1.0, CFG) == MODEL          # near the target: the model acts
    s = free()
    s[8] = 1.0                                              # obstacle at +60 deg, mid range
    assert choose_mode(s, 10.0, CFG) == MODEL
    s[8] = 0.5
    assert choose_mode(s, 10.0, CFG) == RULE
    s = free()
    s[0] = 0.3                                              # behind: does not matter
    assert choose_mode(s, 10.0, CFG) == GOAL_SEEK


def test_goal_seek_actions():
    assert goal_seek_action(0.1, CFG) is Action.KEEP
    assert goal_seek_action(math.radians(40), CFG) is Action.LEFT
    assert goal_seek_action(math.radians(-40), CFG) is Action.RIGHT
    assert goal_seek_action(math.radians(170), CFG) is Action.BACK


def test_rule_turns_away_from_blocked_front():
    s = free()
    s[6] = 0.4
    s[3], s[4], s[5] = 0.5, 0.9, 0.9          # right side tighter
    assert rule_action(s, 0.0, CFG) is Action.LEFT
    s = free()
    s[6] = 0.4
    s[7], s[8], s[9] = 0.5, 0.9, 0.9           # left side tighter
    assert rule_action(s, 0.0, CFG) is Action.RIGHT
    s = np.full(12, 6.0)
    s[3:10] = 0.4                              # boxed in at the front half
    assert rule_action(s, 0.0, CFG) is Action.BACK


def test_rule_with_free_front_heads_for_target_only_if_clear():
    s = free()
    s[9] = 0.5                                  # something at the left side
    assert rule_action(s, math.radians(40), CFG) is Action.LEFT   # sector 7 is clear
    s[0] = 0.5                                  # target behind, but so is an obstacle
    assert rule_action(s, math.radians(170), CFG) is Action.KEEP
    s[0] = 6.0
    assert rule_action(s, math.radians(170), CFG) is Action.BACK


def test_config_validates():
    with pytest.raises(ValueError):
        PolicyConfig(obstacle_near=2.0, obstacle_far=1.0)
    with pytest.raises(ValueError):
        PolicyConfig(obstacle_near=-1.0)
