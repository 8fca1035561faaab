"""The critic's award rule."""
import math

import numpy as np
import pytest

from uhlm_ros.navigation.award import award_value, AwardConfig, Critic, target_visible
from uhlm_ros.navigation.features import target_geometry, wrap_angle

GOAL = (10.0, 0.0)
SCAN = dict(angle_min=-math.pi, angle_increment=math.pi / 6)


def test_award_signs_tiebreak():
    cfg = AwardConfig()
    assert award_value(0.2, False, cfg) == 1
    assert award_value(-0.2, True, cfg) == -1          # farther beats visible by default
    assert award_value(0.0, True, cfg) == 1
    assert award_value(0.0, False, cfg) == 0


def test_award_signs_literal_or():
    cfg = AwardConfig(visibility='or')
    assert award_value(-0.2, True, cfg) == 1
    assert award_value(-0.2, False, cfg) == -1
    assert award_value(0.0, False, cfg) == 0


def test_award_off_ignores_visibility():
    assert award_value(0.0, True, AwardConfig(visibility='off')) == 0


def test_visibility_from_scan():
    pose = (0.0, 0.0, 0.0)                    # target straight ahead, 10 m
    r = np.full(12, np.inf)
    assert target_visible(r, pose=pose, goal=GOAL, **SCAN)
    r[6] = 3.0                                 # the beam ahead hits something at 3 m
    assert not target_visible(r, pose=pose, goal=GOAL, **SCAN)
    r[6] = 9.8                                 # within the margin of the target
    assert target_visible(r, pose=pose, goal=GOAL, margin=0.5, **SCAN)
    r[6] = math.nan
    assert not target_visible(r, pose=pose, goal=GOAL, **SCAN)
    # facing away: the target is behind, beam 0
    r = np.full(12, 2.0)
    r[0] = np.inf
    assert target_visible(r, pose=(0.0, 0.0, math.pi), goal=GOAL, **SCAN)


def test_critic_judges_previous_step():
    c = Critic()
    assert c.observe(1, (0.0, 0.0, 0.0), GOAL, False) is None
    a = c.observe(2, (0.25, 0.0, 0.0), GOAL, False)
    assert a.key == 1 and a.value == 1 and a.progress == pytest.approx(0.25)
    a = c.observe(3, (0.0, 0.0, 0.0), GOAL, False)
    assert a.key == 2 and a.value == -1
    # a teleport is not judged
    assert c.observe(4, (5.0, 5.0, 0.0), GOAL, False) is None
    c.reset()
    assert c.observe(5, (5.0, 5.2, 0.0), GOAL, False) is None


def test_config_validates():
    with pytest.raises(ValueError):
        AwardConfig(visibility='maybe')


def test_critic_does_not_judge_across_a_gap_in_the_stamps():
    c = Critic()
    c.observe(0, (0.0, 0.0, 0.0), GOAL, False)
    assert c.observe(5, (0.1, 0.0, 0.0), GOAL, False, max_gap=7).key == 0
    assert c.observe(15, (0.2, 0.0, 0.0), GOAL, False, max_gap=7) is None   # 10 > 7
    assert c.observe(20, (0.3, 0.0, 0.0), GOAL, False, max_gap=7).key == 15


def test_target_visible_reads_the_beam_nearest_the_bearing_on_random_scans():
    """Random scans, poses and goals: the answer is that of the beam whose angle is nearest
    the target's bearing (the first on a tie), found beam by beam, with the cached angles."""
    rng = np.random.default_rng(9)
    for trial in range(300):
        n = int(rng.integers(1, 360))
        angle_min, inc = float(rng.uniform(-4.0, 4.0)), float(rng.uniform(0.005, 0.8))
        r = rng.uniform(0.0, 8.0, n)
        pose = (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)),
                float(rng.uniform(-4, 4)))
        goal = (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)))
        distance, bearing = target_geometry(pose, goal)
        gaps = [abs(wrap_angle(angle_min + inc * k - bearing)) for k in range(n)]
        best = gaps.index(min(gaps))
        for _ in range(2):              # the second call reads the cached angles
            assert target_visible(r, angle_min, inc, pose, goal, 0.5) == \
                bool(r[best] >= distance - 0.5), trial
