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

Award components (each a critic parameter, each 0 by default, so the default total is exactly
the paper's +1/-1/0 above): the published award ``x`` is the sum of

* ``progress``: the paper's award above (with its visibility variant);
* ``no_progress``: ``no_progress_award`` added to a step with no measurable move
  (``|progress| <= progress_epsilon``, e.g. a 180-degree turn in place, which the tiebreak rule
  awards +1 when the target is visible: with -1 such a turn earns at most 0);
* ``step_cost``: ``-step_cost`` on every judged step;
* ``goal``: ``goal_award`` on the step that reached the goal, from the sim's ``/episode``
  ``goal`` event;
* ``collision``: ``collision_award`` on a step with a contact, from the sim's ``/collision``
  event (every contact; it ends the episode only with the sim's ``stop_on_collision``).

Both events carry the stamp of the observation *after* the step they judge, the same
observation from which the critic judges that step, so :class:`EventPairer` pairs them by that
stamp whatever the order of arrival (the sim publishes the event before the observation, but
two topics give no order guarantee): an event that arrives first is merged into the award; one
that arrives after the award was published yields a supplement award with the same stamp
(the controller learns from the first award of a stamp only, so the headless runner, which
sees the lockstep order, always merges; see msg_docs/critic_node.md).

"Visible" uses the scan, which both the ROS critic and the headless runner have: the beam
nearest to the target's bearing must reach at least ``distance - margin`` (``+inf``, no return,
counts as reaching). With 12 beams the nearest beam can be 15 degrees off the exact bearing; this
is the robot's own view, not ground truth.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.navigation.features import scan_angles, target_geometry, wrap_angle

VISIBILITY_RULES = ('tiebreak', 'or', 'off')


@dataclass(frozen=True)
class AwardConfig:
    """Parameters of the award rule."""

    visibility: str = spec('tiebreak', 'How target visibility enters the award (see '
                           'msg_docs).', choices=VISIBILITY_RULES)
    progress_epsilon: float = spec(1e-3, 'Distance change (m) below which a step counts as no '
                                   'move.', min=0.0, max=1.0)
    visible_margin: float = spec(0.5, 'A beam reaching within this of the target sees it (m).',
                                 min=0.0, max=10.0)
    max_step_distance: float = spec(2.0, 'A jump longer than this (m) is a reset, not judged.',
                                    min=0.0, max=100.0)
    no_progress_award: float = spec(0.0, 'Added to the award of a step with no measurable move '
                                    '(e.g. a turn in place); 0: the paper.', min=-100.0,
                                    max=100.0)
    step_cost: float = spec(0.0, 'Subtracted from the award of every judged step; 0: the '
                            'paper.', min=-100.0, max=100.0)
    goal_award: float = spec(0.0, 'Added to the award of the step that reached the goal '
                             '(/episode goal event); 0: the paper.', min=-1000.0, max=1000.0)
    collision_award: float = spec(0.0, 'Added to the award of a step with a contact '
                                  '(/collision event); 0: the paper.', min=-1000.0, max=1000.0)

    def __post_init__(self):
        if self.visibility not in VISIBILITY_RULES:
            raise ValueError('visibility must be one of %s' % (VISIBILITY_RULES,))
        for name in ('no_progress_award', 'step_cost', 'goal_award', 'collision_award'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError('%s must be finite, got %r' % (name, v))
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
    angles, all_finite = scan_angles(angle_min, angle_increment, r.size)   # cached
    if all_finite:
        i = int(np.argmin(np.abs(wrap_angle(angles - bearing))))
    else:
        finite = np.isfinite(angles)
        if not finite.any():
            return False
        # beams whose angle overflowed are never the nearest (as reduce_scan discards them)
        i = int(np.argmin(np.where(finite,
                                   np.abs(wrap_angle(np.where(finite, angles, 0.0) - bearing)),
                                   np.inf)))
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


COMPONENTS = ('progress', 'no_progress', 'step_cost', 'goal', 'collision')
EVENT_COMPONENTS = {'goal': 'goal_award', 'collision': 'collision_award'}


# The optional per-step record of the components (critic_node's ``award_components`` topic, a
# diagnostic_msgs/DiagnosticArray: one status of this name, one key/value per component and
# ``total``, values as repr of a float; header.stamp = the judged step, as on ``award``).
COMPONENTS_STATUS = 'award_components'


def components_values(award):
    """[(key, text), ...] of an Award's components and total, for the components record."""
    comps = award.components or {}
    out = [(name, repr(float(comps.get(name, 0.0)))) for name in COMPONENTS]
    out.append(('total', repr(float(award.value))))
    return out


def components_from_values(values):
    """{component: float} from a components record's key/values; None when one is missing or
    not a finite number (a record that cannot be trusted is not counted)."""
    out = {}
    for name in COMPONENTS:
        try:
            v = float(values[name])
        except (KeyError, TypeError, ValueError):
            return None
        if not math.isfinite(v):
            return None
        out[name] = v
    return out


def total(components):
    """The award from its components: their sum, an int when every component is one."""
    value = sum(components.values())
    return int(value) if float(value).is_integer() and \
        all(float(v).is_integer() for v in components.values()) else float(value)


@dataclass(frozen=True)
class Award:
    """The award for the step observed under ``key`` (the earlier of the two observations).

    ``value`` is the total (the sum of ``components``, a dict over :data:`COMPONENTS`).
    """

    key: object
    value: float
    progress: float
    visible: bool
    components: dict = None


def step_components(progress, visible, config=AwardConfig()):
    """Components of a judged step before any event (progress, no_progress, step_cost)."""
    moved = abs(progress) > config.progress_epsilon
    return dict(progress=award_value(progress, visible, config),
                no_progress=0.0 if moved else config.no_progress_award,
                step_cost=-config.step_cost, goal=0.0, collision=0.0)


class EventPairer:
    """Pairs the sim's goal and collision events with the award of the step they judge.

    ``judged(obs_key, award)``: the critic judged step ``award.key`` from the observation
    ``obs_key``; returns the award to publish, with the components of the events of
    ``obs_key`` seen so far. ``event(obs_key, kind)``: an event stamped ``obs_key``
    (``'goal'`` or ``'collision'``); returns a supplement Award (same key as the judged step,
    only the event's component) when that step's award is already out, else None (it is
    merged when the award comes). Events whose award parameter is 0 change nothing.
    """

    def __init__(self, config=AwardConfig(), max_keys=64):
        self.config = config
        self.max_keys = int(max_keys)
        self._events = {}        # obs_key -> set of kinds waiting for the judged award
        self._published = {}     # obs_key -> (judged key, set of kinds already included)

    def _value(self, kind):
        return float(getattr(self.config, EVENT_COMPONENTS[kind]))

    def judged(self, obs_key, award):
        kinds = self._events.pop(obs_key, set())
        comps = dict(award.components or step_components(award.progress, award.visible,
                                                         self.config))
        for kind in kinds:
            comps[kind] = comps.get(kind, 0.0) + self._value(kind)
        self._published[obs_key] = (award.key, set(kinds))
        self._trim(self._published)
        return Award(award.key, total(comps), award.progress, award.visible, comps)

    def event(self, obs_key, kind):
        if kind not in EVENT_COMPONENTS:
            raise ValueError('event must be one of %s, got %r'
                             % (tuple(EVENT_COMPONENTS), kind))
        if self._value(kind) == 0.0:
            return None
        done = self._published.get(obs_key)
        if done is None:
            self._events.setdefault(obs_key, set()).add(kind)
            self._trim(self._events)
            return None
        key, kinds = done
        if kind in kinds:
            return None              # a duplicate event
        kinds.add(kind)
        comps = dict.fromkeys(COMPONENTS, 0.0)
        comps[kind] = self._value(kind)
        return Award(key, total(comps), 0.0, False, comps)

    def _trim(self, table):
        while len(table) > self.max_keys:
            table.pop(next(iter(table)))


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
            self._prev = None   # a non-finite pose or goal is not judged, nor the next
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
        comps = step_components(progress, visible, self.config)
        return Award(prev_key, total(comps), float(progress), bool(visible), comps)
