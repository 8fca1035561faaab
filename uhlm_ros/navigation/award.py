"""The critic's award rule (section IV) and the bookkeeping that matches it to its step.

Section IV: "the robot got positive award when next position of robot was closer to target or
the robot could look directly the target not covered by any obstacle. The robot got the
punishment when next position was more far from target in contrary to previous one."

The step judged is the one whose command moved the robot from ``pose_k`` to ``pose_k+1``.
With ``progress = |goal - pose_k| - |goal - pose_k+1|`` (metres, > 0 when closer) and
``visible`` = the target can be seen from ``pose_k+1``:

* ``visibility='tiebreak'`` (default): ``progress > eps`` gives +1, ``progress < -eps`` gives
  -1, otherwise (no measurable move, e.g. a turn in place) +1 if visible, else 0.
* ``visibility='or'``: the literal sentence: +1 if closer *or* visible, -1 if farther and not
  visible, else 0. The paper's two sentences contradict each other for a move away from a
  visible target; read literally, visibility wins, and in an open world almost every step is
  awarded, so punishment (the half of the model that repels) nearly never happens. That is why
  it is not the default.
* ``visibility='off'``: progress only.

"Visible" uses the scan, which both the ROS critic and the headless runner have: the beam
nearest to the target's bearing must reach at least ``distance - margin`` (``+inf``, no return,
counts as reaching). With 12 beams the nearest beam can be 15 degrees off the exact bearing; this
is the robot's own view, not ground truth.
"""
from dataclasses import dataclass
import math

import numpy as np

from uhlm_ros.navigation.features import target_geometry, wrap_angle

VISIBILITY_RULES = ('tiebreak', 'or', 'off')


@dataclass(frozen=True)
class AwardConfig:
    """Parameters of the award rule."""

    visibility: str = 'tiebreak'
    progress_epsilon: float = 1e-3
    visible_margin: float = 0.5
    max_step_distance: float = 2.0

    def __post_init__(self):
        if self.visibility not in VISIBILITY_RULES:
            raise ValueError('visibility must be one of %s' % (VISIBILITY_RULES,))
        for name in ('progress_epsilon', 'visible_margin', 'max_step_distance'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError('%s must be finite and >= 0, got %r' % (name, v))


def target_visible(ranges, angle_min, angle_increment, pose, goal, margin=0.5):
    """True when the scan beam nearest to the target's bearing is not blocked before it."""
    r = np.asarray(ranges, dtype=float).ravel()
    if r.size == 0 or not (math.isfinite(angle_min) and math.isfinite(angle_increment)):
        return False
    distance, bearing = target_geometry(pose, goal)
    angles = angle_min + angle_increment * np.arange(r.size)
    i = int(np.argmin(np.abs(wrap_angle(angles - bearing))))
    reading = r[i]
    if math.isnan(reading) or reading == -np.inf:
        return False
    return bool(reading >= distance - margin)


def award_value(progress, visible, config=AwardConfig()):
    """+1, -1 or 0 for a step's progress toward the target (m) and the target's visibility."""
    eps = config.progress_epsilon
    if config.visibility == 'or':
        if progress > eps or visible:
            return 1
        return -1 if progress < -eps else 0
    if progress > eps:
        return 1
    if progress < -eps:
        return -1
    return 1 if (visible and config.visibility == 'tiebreak') else 0


@dataclass(frozen=True)
class Award:
    """The award for the step observed under ``key`` (the earlier of the two observations)."""

    key: object
    value: int
    progress: float
    visible: bool


class Critic:
    """Judges each step from consecutive observations; the same code runs in the critic node and
    the headless runner.

    ``observe`` takes the observation of step k+1 and returns the award of step k (or None for
    the first observation of an episode, across a gap in the stamps, or across a jump no
    command could make).
    """

    def __init__(self, config=AwardConfig()):
        self.config = config
        self._prev = None

    def reset(self):
        """Forget the previous observation (a new episode starts)."""
        self._prev = None

    def observe(self, key, pose, goal, visible, max_gap=None):
        """Observation ``key`` at ``pose`` with ``goal`` (x, y); return the previous step's Award.

        With ``max_gap``, two observations whose keys differ by more than it are not one step
        apart (an episode boundary, a lost message): the earlier one is not judged.
        """
        if not all(math.isfinite(v) for v in (pose[0], pose[1], goal[0], goal[1])):
            self._prev = None   # issue 12: a non-finite pose or goal is not judged, nor the next
            return None
        prev, self._prev = self._prev, (key, tuple(pose))
        if prev is None:
            return None
        prev_key, prev_pose = prev
        if max_gap is not None and key - prev_key > max_gap:
            return None
        step = math.hypot(pose[0] - prev_pose[0], pose[1] - prev_pose[1])
        if step > self.config.max_step_distance:
            return None   # a teleport (reset, new episode): no command of ours did this
        progress = target_geometry(prev_pose, goal)[0] - target_geometry(pose, goal)[0]
        value = award_value(progress, visible, self.config)
        return Award(prev_key, value, float(progress), bool(visible))
