"""The boundary search: a follow along one straight wall never turns back (the loop test
alone switches side)."""
import math

from test_navigation_boundary import sectors

from uhlm_ros.navigation.actions import Action
from uhlm_ros.navigation.boundary import BoundaryFollower, FOLLOW, RIGHT_SIDE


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


def test_loop_search_never_turns_back_on_the_same_walk():
    f = BoundaryFollower()
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (0.0, -10.0))
    out = walk(f, 60)
    assert all(r == '' for r, _ in out) and f.side == RIGHT_SIDE and f.mode == FOLLOW
