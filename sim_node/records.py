"""The sim's record on the ``episode`` topic, encoded and decoded in one place.

An episode event travels as one diagnostic_msgs/DiagnosticStatus (name ``episode``, message =
the event) whose key/value pairs are :meth:`EpisodeEvent.values`. It lives here, not in
:mod:`uhlm_ros.records` (which re-exports it beside the controller's records), because the sim
must not import uhlm_ros. Pure Python: the nodes wrap the pairs into KeyValue messages.
"""
from dataclasses import dataclass
import math

EVENTS = ('start', 'goal', 'timeout', 'collision', 'aborted', 'finished')
END_EVENTS = ('goal', 'timeout', 'collision', 'aborted')
STATUS_NAME = 'episode'


@dataclass(frozen=True)
class EpisodeEvent:
    """One episode event of the sim, stamped (``key``, ns) with the observation it concerns."""

    key: int
    event: str
    episode: int
    steps: int = 0
    sim_time: float = math.nan
    collisions: int = 0
    path_length: float = math.nan
    x: float = math.nan
    y: float = math.nan
    yaw: float = math.nan
    world: str = ''
    episodes_ended: int = 0

    @property
    def ends_episode(self):
        return self.event in END_EVENTS

    def values(self):
        """[(key, text), ...] as published (the key is the message stamp, not a value)."""
        return [('episode', str(self.episode)), ('event', self.event),
                ('steps', str(self.steps)), ('sim_time', '%.*f' % (9, self.sim_time)),
                ('collisions', str(self.collisions)), ('path_length', repr(self.path_length)),
                ('x', repr(self.x)), ('y', repr(self.y)), ('yaw', repr(self.yaw)),
                ('world', self.world), ('episodes_ended', str(self.episodes_ended))]

    @classmethod
    def from_values(cls, key, message, values):
        """Decode ``values`` ({key: text}); a missing or unreadable field gets its default."""
        def num(name, kind, default):
            try:
                return kind(values[name])
            except (KeyError, TypeError, ValueError):
                return default
        return cls(key=int(key), event=values.get('event', message),
                   episode=num('episode', int, -1), steps=num('steps', int, 0),
                   sim_time=num('sim_time', float, math.nan),
                   collisions=num('collisions', int, 0),
                   path_length=num('path_length', float, math.nan), x=num('x', float, math.nan),
                   y=num('y', float, math.nan), yaw=num('yaw', float, math.nan),
                   world=values.get('world', ''), episodes_ended=num('episodes_ended', int, 0))
