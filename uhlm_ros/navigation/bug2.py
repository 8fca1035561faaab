"""``rules: bug2``: the textbook Bug2 algorithm (Lumelsky and Stepanov) as a rule base.

The classical complete algorithm a roboticist compares a learning robot with, on the same
sensors (12 sectors, pose, goal) and the same four actions as the hybrid:

* the *m-line* runs from the episode's first pose to the goal;
* go mode: head for the goal (the same goal-seeking rule as the hybrid,
  :func:`~uhlm_ros.navigation.boundary.safe_goal_action`) until the front is blocked (the same
  hit test as the boundary rule base);
* follow mode: follow the boundary on a fixed side (the obstacle on the right: Bug2 turns
  left at every hit), with the same wall-following step as the rule base
  (:func:`~uhlm_ros.navigation.boundary.follow_action`);
* leave when back on the m-line (within ``m_line_tolerance``, which must exceed half a step,
  0.125 m, or a crossing is missed) at a point nearer the goal than the hit point by
  ``leave_margin``, when the robot can move toward the goal (the goal's sector reads at least
  ``obstacle_near``: not a hit at once);
* back at the hit point after going round (loop detection as in the rule base): the goal is
  unreachable for Bug2, which keeps following (the textbook stops; stopping here would only
  wait for the timeout).

Bug2 decides every step itself: with ``rules: bug2`` the agent hands it the sectors, pose and
goal and carries out its action; no learner is asked (Bug2 has no model zone).
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.navigation.boundary import (BoundaryConfig, FOLLOW, follow_action,
                                          front_blocked, GO, goal_sector, RIGHT_SIDE,
                                          safe_goal_action)
from uhlm_ros.navigation.features import target_geometry
from uhlm_ros.navigation.policy import PolicyConfig


@dataclass(frozen=True)
class Bug2Config:
    """Bug2's own threshold (the others are the boundary rule base's)."""

    m_line_tolerance: float = spec(0.2, 'Distance (m) to the m-line that counts as on it (must '
                                   'exceed half a step, 0.125 m).', min=0.13, max=10.0)

    def __post_init__(self):
        if not (math.isfinite(self.m_line_tolerance) and self.m_line_tolerance > 0.0):
            raise ValueError('bug2.m_line_tolerance must be finite and > 0')


class Bug2:
    """Bug2 with the hybrid's sensors and actions (see the module docstring)."""

    def __init__(self, config=Bug2Config(), policy=PolicyConfig(), boundary=BoundaryConfig()):
        self.configure(config, policy, boundary)
        self.reset()

    def configure(self, config, policy, boundary):
        """Use the agent's thresholds (obstacle_near and the boundary follower's)."""
        self.m_line_tolerance = float(config.m_line_tolerance)
        self.policy = policy
        self.config = boundary

    def reset(self):
        """Forget the m-line and the hit point (a new episode starts)."""
        self.start = None
        self.mode = GO
        self.hit_point = None
        self.d_hit = math.inf
        self._last = None

    def m_line_distance(self, pose, goal):
        """Distance (m) from ``pose`` to the segment start-goal."""
        sx, sy = self.start
        gx, gy = goal[0], goal[1]
        vx, vy = gx - sx, gy - sy
        n2 = vx * vx + vy * vy
        t = 0.0 if n2 == 0.0 else max(0.0, min(1.0, ((pose[0] - sx) * vx +
                                                     (pose[1] - sy) * vy) / n2))
        return math.hypot(pose[0] - (sx + t * vx), pose[1] - (sy + t * vy))

    def act(self, sectors, pose, goal):
        """The Bug2 action for this observation."""
        d = np.asarray(sectors, dtype=float)
        if self.start is None:
            self.start = (float(pose[0]), float(pose[1]))
        stuck = False
        if self._last is not None:
            prev, forward = self._last
            stuck = forward and math.hypot(pose[0] - prev[0], pose[1] - prev[1]) < \
                self.config.stuck_distance
        distance, bearing = target_geometry(pose, goal)
        if self.mode == FOLLOW:
            on_line = self.m_line_distance(pose, goal) <= self.m_line_tolerance
            if on_line and distance < self.d_hit - self.config.leave_margin \
                    and d[goal_sector(bearing)] >= min(distance, self.policy.obstacle_near):
                self.mode = GO
                action = safe_goal_action(d, bearing, self.policy)
            else:
                action = follow_action(d, RIGHT_SIDE, self.policy, self.config, stuck)
        elif front_blocked(d, self.policy, self.config, stuck):
            self.mode = FOLLOW
            self.hit_point = (float(pose[0]), float(pose[1]))
            self.d_hit = distance
            action = follow_action(d, RIGHT_SIDE, self.policy, self.config, stuck)
        else:
            action = safe_goal_action(d, bearing, self.policy)
        self._last = (tuple(pose), int(action) != 3)
        return action
