"""Issue 9c: the follower's opt-in early-leave hook (default: the rule base exactly), its
fallback to the complete rule once an early leave leads back, and the headroom tool's leave
policies."""
import math

import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.headroom import FixedChoice, headroom, policies, run_policy
from uhlm_ros.navigation.boundary import BoundaryFollower, FOLLOW, GO, RIGHT_SIDE

GOAL = (10.0, 0.0)


def _following(hook=None):
    """A follower following a wall on its right from a hit at (5, 0), goal 5 m ahead."""
    f = BoundaryFollower()
    f.leave_hook = hook
    f.start_follow(RIGHT_SIDE, (5.0, 0.0, 0.0), GOAL)
    return f


def _free_ahead():
    d = np.full(12, 0.6)        # the wall close round the robot ...
    d[6] = 3.0                  # ... but the goal's sector (ahead) reads free
    return d


def test_no_hook_follows_where_the_goal_is_free_but_the_rule_waits():
    f = _following()
    pose = (5.2, 0.4, 0.0)      # farther from the goal than at the hit point: the rule waits
    assert not f.should_leave(_free_ahead(), pose, GOAL)
    kind, _, reason = f.plan(_free_ahead(), pose, GOAL)
    assert (kind, reason, f.mode) == ('follow', '', FOLLOW)


def test_hook_is_asked_only_where_the_goal_is_free_and_true_leaves_early():
    asked = []

    def hook(d, pose, goal, follower):
        asked.append(pose)
        return True
    f = _following(hook)
    d_hit = f.d_hit
    blocked = _free_ahead()
    blocked[6] = 0.8            # goal direction not free: not asked
    assert f.plan(blocked, (5.2, 0.4, 0.0), GOAL)[2] == ''
    assert asked == []
    kind, _, reason = f.plan(_free_ahead(), (5.2, 0.45, 0.0), GOAL)
    assert (kind, reason, f.mode) == ('go', 'early leave', GO)
    assert len(asked) == 1 and f.early_leaves == 1
    assert f.d_hit == d_hit     # the hit distance is kept: it only ever decreases


def test_hook_false_keeps_following():
    f = _following(lambda *a: False)
    assert f.plan(_free_ahead(), (5.2, 0.4, 0.0), GOAL)[2] == ''
    assert f.mode == FOLLOW and f.early_leaves == 0


def test_an_early_leave_that_leads_back_disables_early_leaves():
    calls = []
    f = _following(lambda *a: calls.append(1) or True)
    f.plan(_free_ahead(), (5.2, 0.4, 0.0), GOAL)
    assert f.early_ok and f.mode == GO
    wall = np.full(12, 6.0)
    wall[6] = 0.5               # front blocked at (5.1, 0.1): back at the first hit point
    assert f.plan(wall, (5.1, 0.1, 0.0), GOAL)[0] == 'hit'
    assert not f.early_ok
    f.act_hit(wall, (5.1, 0.1, 0.0), GOAL, side=RIGHT_SIDE)
    assert f.plan(_free_ahead(), (5.3, 0.5, 0.0), GOAL)[2] == ''     # the rule only now
    assert len(calls) == 1
    f.reset()
    assert f.early_ok and f.early_leaves == 0


def test_a_loop_after_an_early_leave_disables_early_leaves():
    f = _following(lambda *a: True)
    f.plan(_free_ahead(), (5.2, 0.4, 0.0), GOAL)
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (10.0, 5.0))
    f.check_loop((3.0, 0.0))
    assert f.plan(np.full(12, 0.6), (0.1, 0.1, 0.0), (10.0, 5.0))[2] == 'loop: switch side'
    assert not f.early_ok


def test_fixed_never_leave_early_is_the_rules_condition_exactly():
    class Never(FixedChoice):
        asked = 0

        def leave_early(self, d, pose, goal, follower):
            Never.asked += 1
            return False
    # the boundary rule base, where the hook is asked (the default became rules: map in 8e)
    cfg = RunConfig(world='double_u', episodes=2, seed=0, learner='rules',
                    controller={'rules': 'boundary'})
    rules, _ = run_headless(cfg)
    never, _ = run_headless(cfg, learner=Never(leave='greedy'))   # asked, never leaves
    assert Never.asked > 0
    assert [(e.steps, e.path_ratio) for e in never.episodes] == \
        [(e.steps, e.path_ratio) for e in rules.episodes]
    assert run_policy('double_u', 0, 2, 'rule', 'rule', 'rule') == \
        run_policy('double_u', 0, 2, 'rule', 'rule')


def test_greedy_and_loose_leaves_change_the_episodes():
    rule = run_policy('u_trap', 0, 3, 'rule', 'rule', 'rule')
    loose = run_policy('u_trap', 0, 3, 'rule', 'rule', 'loose')
    assert [r[1] for r in rule] != [r[1] for r in loose]
    assert FixedChoice(leave='loose').early_clear < 1.5
    f = BoundaryFollower()
    f.d_hit, f.hit_point = 5.0, (0.0, 0.0)
    assert FixedChoice(leave='not_farther').leave_early(None, (1.0, 0.0, 0.0), (5.0, 0.0), f)
    assert not FixedChoice(leave='not_farther').leave_early(None, (-1.0, 0.0, 0.0),
                                                            (5.0, 0.0), f)
    assert not FixedChoice(leave='departed').leave_early(None, (1.0, 0.0, 0.0), GOAL, f)
    assert FixedChoice(leave='departed').leave_early(None, (3.0, 0.0, 0.0), GOAL, f)
    assert FixedChoice().leave_early is None


def test_headroom_with_leave_triples_uses_the_all_rule_policy_as_base():
    pols = policies(('rule',), ('rule',), ('rule', 'greedy'))
    assert pols == [('rule', 'rule', 'rule'), ('rule', 'rule', 'greedy')]
    res = {('w', 0, 'rule', 'rule', 'rule'): [(True, 100, 2.0)],
           ('w', 0, 'rule', 'rule', 'greedy'): [(True, 80, 1.5)],
           ('w', 1, 'rule', 'rule', 'rule'): [(True, 90, 2.0)],
           ('w', 1, 'rule', 'rule', 'greedy'): [(False, 240, math.nan)]}
    out = headroom(res, ['w'], 2, pols)['w']
    assert out['rule']['steps'] == 95.0
    assert out['best']['policy'] == 'rule/rule/rule'     # 95 vs 160
    assert out['oracle']['steps'] == 85.0 and out['oracle']['rule_is_best'] == 1


def test_leave_chances_counts_the_hooks_questions():
    from uhlm_ros.experiments.headroom import leave_chances
    n = leave_chances('double_u', 0, 2)
    assert n > 0
    assert n == leave_chances('double_u', 0, 2)      # deterministic per seed
