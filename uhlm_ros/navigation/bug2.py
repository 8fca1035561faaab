"""``bug2``: the textbook Bug2 algorithm (Lumelsky and Stepanov) as a condition, no learning.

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

Unlike a model-zone learner, Bug2 acts at every step (``controls_all``): the agent hands it the
sectors, pose and goal and carries out its action. ``predict`` returns None (no model) so the
rest of the interface is the one every learner has.
"""
import math

import numpy as np

from uhlm_ros.navigation.boundary import (BoundaryConfig, FOLLOW, follow_action,
                                          front_blocked, GO, goal_sector, RIGHT_SIDE,
                                          safe_goal_action)
from uhlm_ros.navigation.features import target_geometry
from uhlm_ros.navigation.policy import PolicyConfig


class Bug2Learner:
    """Bug2 with the hybrid's sensors and actions (see the module docstring)."""

    name = 'bug2'
    learns = False
    controls_all = True
    n_clusters = 0
    vigilance = math.nan

    def __init__(self, m_line_tolerance=0.2, policy=PolicyConfig(), config=BoundaryConfig()):
        if not (math.isfinite(m_line_tolerance) and m_line_tolerance > 0.0):
            raise ValueError('m_line_tolerance must be finite and > 0')
        self.m_line_tolerance = float(m_line_tolerance)
        self.configure(policy, config)
        self.end_episode()

    def configure(self, policy, config):
        """Use the agent's thresholds (obstacle_near and the boundary follower's)."""
        self.policy = policy
        self.config = config

    def end_episode(self):
        """Forget the m-line and the hit point (a new episode starts)."""
        self.start = None
        self.mode = GO
        self.hit_point = None
        self.d_hit = math.inf
        self._last = None

    def predict(self, x):
        return None

    def learn(self, x, award, y=None):
        return None

    def save(self, path, extra=None):
        """Nothing is learned, so nothing is saved."""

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
