"""Every record of the graph, encoded and decoded in one place (pure Python, no rclpy).

The controller publishes :class:`Decision` and :class:`Learned` on ``uhlm/steps`` (one
diagnostic_msgs/DiagnosticStatus each, named ``uhlm/decision`` / ``uhlm/learned``, key/value
pairs from :meth:`values`), the critic publishes :class:`Award` as a
geometry_msgs/Vector3Stamped, the sim publishes :class:`EpisodeEvent` on ``episode``. The
graph's monitor decodes them with the same classes, and the headless runner records the same
objects, so a field is named in exactly one place. Every record carries ``key``: the stamp (ns)
of the observation it belongs to.
"""
from dataclasses import dataclass
import math

from sim_node.records import END_EVENTS, EpisodeEvent, EVENTS, STATUS_NAME as EPISODE_STATUS
from uhlm_ros.navigation.wire import record_float

__all__ = ['Award', 'Decision', 'decode_status', 'END_EVENTS', 'EPISODE_STATUS', 'EpisodeEvent',
           'EVENTS', 'Learned', 'TERMINAL']

TERMINAL = 'terminal'       # mode of the row of an episode's last observation (no command)


def _num(values, name, kind, default):
    try:
        return kind(values[name])
    except (KeyError, TypeError, ValueError):
        return default


def _as(kind, value, default):
    try:
        return kind(value)
    except (TypeError, ValueError):
        return default


def _bool(text):
    return str(text) == 'True'


@dataclass(frozen=True)
class Decision:
    """The controller's answer to one observation (and the state it decided in)."""

    STATUS = 'uhlm/decision'

    key: int
    mode: str
    action: int
    linear: float
    angular: float
    x: float
    y: float
    yaw: float
    clusters: int
    vigilance: float
    outputs: tuple = ()

    @property
    def pose(self):
        return self.x, self.y, self.yaw

    def values(self):
        """[(key, text), ...]: floats as repr, so decoding gives the very same number; a
        non-finite float as '' (wire.record_float), decoded as NaN."""
        return [('key', str(self.key)), ('mode', self.mode), ('action', str(self.action)),
                ('linear', record_float(self.linear)), ('angular', record_float(self.angular)),
                ('x', record_float(self.x)), ('y', record_float(self.y)),
                ('yaw', record_float(self.yaw)), ('clusters', str(self.clusters)),
                ('vigilance', record_float(self.vigilance)),
                ('outputs', ' '.join(record_float(o) for o in self.outputs))]

    @classmethod
    def from_values(cls, key, values):
        outputs = tuple(float(o) for o in values.get('outputs', '').split())
        return cls(key=int(key), mode=values.get('mode', ''),
                   action=_num(values, 'action', int, -1),
                   linear=_num(values, 'linear', float, math.nan),
                   angular=_num(values, 'angular', float, math.nan),
                   x=_num(values, 'x', float, math.nan), y=_num(values, 'y', float, math.nan),
                   yaw=_num(values, 'yaw', float, math.nan),
                   clusters=_num(values, 'clusters', int, 0),
                   vigilance=_num(values, 'vigilance', float, math.nan), outputs=outputs)

    def as_terminal(self):
        """The row of an episode's last observation: the sim discards its command."""
        return Decision(self.key, TERMINAL, -1, 0.0, 0.0, self.x, self.y, self.yaw,
                        self.clusters, self.vigilance)


@dataclass(frozen=True)
class Learned:
    """One learning step: the award of step ``key`` applied to its kept record."""

    STATUS = 'uhlm/learned'

    key: int
    award: int
    x: float
    y: float
    branch: str = ''
    created: bool = False
    cluster: int = -1
    cluster_award: int = 0
    trained: object = None
    vigilance: float = math.nan
    clusters: int = 0

    @classmethod
    def from_step(cls, learned, clusters):
        """From a :class:`~uhlm_ros.navigation.agent` learning result and the cluster count."""
        info = learned.info
        return cls(key=learned.key, award=int(learned.award), x=float(learned.pose[0]),
                   y=float(learned.pose[1]), branch=getattr(info, 'branch', ''),
                   created=bool(getattr(info, 'created', False)),
                   cluster=_as(int, getattr(info, 'cluster', -1), -1),
                   cluster_award=_as(int, getattr(info, 'cluster_award', 0), 0),
                   trained=getattr(info, 'trained', None),
                   vigilance=_as(float, getattr(info, 'vigilance', math.nan), math.nan),
                   clusters=int(clusters))

    def values(self):
        return [('key', str(self.key)), ('award', str(self.award)),
                ('x', record_float(self.x)), ('y', record_float(self.y)),
                ('branch', self.branch), ('created', str(self.created)),
                ('cluster', str(self.cluster)), ('cluster_award', str(self.cluster_award)),
                ('trained', str(self.trained)), ('vigilance', record_float(self.vigilance)),
                ('clusters', str(self.clusters))]

    @classmethod
    def from_values(cls, key, values):
        return cls(key=int(key), award=_num(values, 'award', int, 0),
                   x=_num(values, 'x', float, math.nan), y=_num(values, 'y', float, math.nan),
                   branch=values.get('branch', ''), created=_bool(values.get('created')),
                   cluster=_num(values, 'cluster', int, -1),
                   cluster_award=_num(values, 'cluster_award', int, 0),
                   trained=values.get('trained'),
                   vigilance=_num(values, 'vigilance', float, math.nan),
                   clusters=_num(values, 'clusters', int, 0))


@dataclass(frozen=True)
class Award:
    """The critic's judgement of step ``key``: the total award (a finite real; the paper's
    +1/-1/0 when every extra component is 0), progress (m), target visible."""

    key: int
    value: float
    progress: float = 0.0
    visible: bool = False

    def vector(self):
        """(x, y, z) of the Vector3Stamped: award, progress, 1.0 if the target was visible."""
        return float(self.value), float(self.progress), 1.0 if self.visible else 0.0

    @classmethod
    def from_vector(cls, key, x, y, z):
        """Decode; ValueError when x is not finite (a bad award is never learned).

        Any finite total of the critic's components is an award; an integral value
        decodes as an int, so the paper's +1/-1/0 stay exactly what they were."""
        x = float(x)
        if not math.isfinite(x):
            raise ValueError('award %r: must be finite' % (x,))
        value = int(x) if x.is_integer() else x
        y = float(y) if math.isfinite(y) else 0.0
        return cls(key=int(key), value=value, progress=y, visible=z > 0.5)


_BY_STATUS = {Decision.STATUS: Decision, Learned.STATUS: Learned}


def decode_status(name, message, key, values):
    """A record from one DiagnosticStatus (name, message, {key: text}), or None if unknown."""
    if name == EPISODE_STATUS:
        return EpisodeEvent.from_values(key, message, values)
    cls = _BY_STATUS.get(name)
    return cls.from_values(key, values) if cls is not None else None
