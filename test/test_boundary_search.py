"""The doubling (cow-path) search along a boundary (``follow_search: doubling``, issue 8c), and
that the default ``loop`` search is the second round's rule base unchanged."""
import math

import numpy as np
import pytest
from test_navigation_boundary import box, drive, scene, sectors

from uhlm_ros.navigation.actions import Action
from uhlm_ros.navigation.agent import AgentConfig
from uhlm_ros.navigation.boundary import (BoundaryConfig, BoundaryFollower, FOLLOW, GO,
                                          RIGHT_SIDE)


def walk(follower, steps, step=0.25):
    """Drive ``follower`` along a straight wall 0.6 m away with the goal behind the wall;
    the walk turns round whenever the follower commands a 180-degree turn. Returns the
    reasons of the plan and the travel at each step."""
    x, heading, travel, out = 0.0, 1.0, 0.0, []
    goal = (0.0, -10.0)
    for _ in range(steps):
        yaw = 0.0 if heading > 0 else math.pi
        # the wall (y = -0.6) is on the right heading east and on the left heading west
        d = sectors(s3=0.6, s4=0.69, s2=0.69) if heading > 0 else \
            sectors(s9=0.6, s8=0.69, s10=0.69)
        pose = (x, 0.0, yaw)
        kind, action, reason = follower.plan(d, pose, (x, goal[1]))
        out.append((reason, travel))
        follower.note_command(pose, action)
        if action == Action.BACK:
            heading = -heading
        else:
            x += heading * step
            travel += step
    return out


def test_doubling_turns_back_after_b_then_2b_then_4b():
    f = BoundaryFollower(config=BoundaryConfig(follow_search='doubling', search_budget=2.0))
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (0.0, -10.0))
    out = walk(f, 80)
    turns = [t for reason, t in out if reason == 'search: turn back']
    assert len(turns) == 3
    legs = np.diff([0.0] + turns)
    # leg k ends once its travel exceeds b 2^k (one 0.25 m step of slack)
    for k, leg in enumerate(legs):
        assert 2.0 * 2 ** k < leg <= 2.0 * 2 ** k + 0.25 + 1e-9
    assert f.turns_back == 3 and f.leg == 3 and f.mode == FOLLOW
    assert f.hit_list[-1][2] == f.side                # the hit list keeps the side followed last
    assert 'loop: switch side' not in [r for r, _ in out]


def test_loop_search_never_turns_back_on_the_same_walk():
    f = BoundaryFollower()                            # the default: loop, as in round two
    assert f.config.follow_search == 'loop' and not f.doubling
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (0.0, -10.0))
    out = walk(f, 60)
    assert all(r == '' for r, _ in out) and f.side == RIGHT_SIDE and f.leg == 0


def test_doubling_leaves_at_the_first_loop():
    f = BoundaryFollower(config=BoundaryConfig(follow_search='doubling', loop_radius=0.5,
                                               loop_departure=1.5))
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (10.0, 0.0))
    assert f.check_loop((2.0, 0.0)) == ''
    assert f.check_loop((0.2, 0.1)) == 'leave'         # round the whole boundary: leave
    assert f.mode == GO and f.d_hit == math.inf


def test_a_revisited_hit_point_resumes_the_search_at_the_next_leg():
    f = BoundaryFollower(config=BoundaryConfig(follow_search='doubling', search_budget=2.0))
    wall = sectors(s6=0.5, s5=0.58, s7=0.58)
    f.act_hit(wall, (5.0, 0.0, 0.0), (10.0, 0.0), side=RIGHT_SIDE)
    f.turn_back((6.0, 0.0, 0.0))
    assert f.leg == 1
    f.leave()
    f.last_leave = None
    f.act_hit(wall, (5.3, 0.2, 0.0), (10.0, 0.0))
    assert f.leg == 2 and f.side == RIGHT_SIDE         # other side than the last leg there


# A long wall across the room leaves its opening at the west end; the goal is behind it, a
# little east of north, so the rule base's side at the hit (turn toward the goal's bearing)
# sends the robot east, into the dead end against the arena wall.
LONG_WALL = [box(7.75, 5.0, 8.5, 0.3)]                # x from 3.5 to 12 (the east wall)


def crossing_travel(path):
    """Metres driven before the robot first gets north of the wall's end."""
    k = int(np.argmax(path[:, 1] > 5.3))
    assert path[k, 1] > 5.3
    return float(np.sum(np.hypot(*np.diff(path[:k + 1], axis=0).T)))


def test_doubling_finds_the_opening_on_the_side_not_chosen_first_within_the_bound():
    spec = scene(LONG_WALL, (6.0, 3.0, math.pi / 2), (7.0, 9.0))
    cfg = AgentConfig(boundary=BoundaryConfig(follow_search='doubling', search_budget=3.0))
    world, path, agent = drive(spec, steps=240, config=cfg)
    assert world.outcome == 'goal'
    f = agent.follower
    assert f.turns_back >= 1                           # the first side was the wrong one
    assert path[:, 0].max() > 7.0                      # it did go east first
    # the cow-path bound: to an opening at distance D along the boundary the search travels
    # at most 9 D (D: from the hit point, x = 6, round the wall's end at x = 3.5; plus the
    # 1.25 m from the start to the hit point and the goal approach's first metre)
    hit_to_end = 6.0 - 3.5 + 0.6
    assert crossing_travel(path) < 9.0 * hit_to_end + 1.25 + 1.0
    loop_world, loop_path, _ = drive(spec, steps=240)  # the loop search: the whole room first
    assert loop_world.outcome != 'goal' or loop_world.steps > world.steps


def test_follow_search_parameters_are_checked_and_reach_the_config():
    from uhlm_ros.params import agent_config, check_values, controller_params
    with pytest.raises(ValueError):
        BoundaryConfig(follow_search='spiral')
    with pytest.raises(ValueError):
        BoundaryConfig(search_budget=0.0)
    with pytest.raises(ValueError):
        BoundaryConfig(search_budget=math.inf)
    values = check_values(controller_params(), {'follow_search': 'doubling',
                                                'search_budget': 6.0})
    cfg = agent_config(values)
    assert cfg.boundary.follow_search == 'doubling' and cfg.boundary.search_budget == 6.0
