"""The live view: ``uhlm-graph --foxglove [PORT]`` serves the graph's topics over the Foxglove
WebSocket protocol on localhost, for the Foxglove app (desktop or browser: "Open connection",
"Foxglove WebSocket", ``ws://localhost:8765``).

Fed from what the monitor already receives: the monitor's raw readers (the bag's, no
deserialisation) hand every message of :data:`uhlm_ros.graph.monitor.BAG_TOPICS` and the
``/tf`` synthesized from the odometry (:func:`uhlm_ros.graph.bag.tf_from_odometry`) to
:meth:`LiveView.write`, which logs the CDR bytes as they are on a channel with the type's full
``ros2msg`` definition (the bag's schema text) and encoding ``cdr``. Two channels exist only
here, made from the same messages:

* ``uhlm/path`` (``nav_msgs/msg/Path``, frame of the odometry): the robot's poses of the
  episode under way, cut at each episode's start event; at most :data:`PATH_POSES` poses, sent
  at most every :data:`PATH_PERIOD` s of wall time and only while a client subscribes;
* ``uhlm/episodes`` (JSON): one message per episode end: ``episode``, ``outcome``, ``steps``,
  ``path_length``, ``collisions``, ``sim_time`` (the Plot panel of steps per episode).

Time is the sim's: each message is logged at the sim time of the latest odometry (so the plots'
time axis and the 3D panel's transforms share one clock) and the server announces it
(capability ``Time``). The server is the ``foxglove-sdk`` package (the optional extra
``[viz]``); without it :class:`LiveView` raises :class:`VizUnavailable` with the line that says
how to install it. Free of rclpy.
"""
import os
import sys
import time

from uhlm_ros.graph import bag as _bag

DEFAULT_PORT = 8765
HOST = '127.0.0.1'             # localhost only: the protocol has no authentication
PIN = 'foxglove-sdk==0.30.3'   # setup.py's [viz] extra, requirements.txt
INSTALL_HINT = ("--foxglove needs the optional extra [viz]: pip install 'uhlm_ros[viz]' "
                "(in this checkout: .venv/bin/pip install %s)" % PIN)
PATH_TYPE = 'nav_msgs/msg/Path'
ODOM_TYPE = 'nav_msgs/msg/Odometry'
PATH_POSES = 2000
PATH_PERIOD = 0.1
EPISODES_SCHEMA = {
    'type': 'object',
    'properties': {'episode': {'type': 'integer'}, 'outcome': {'type': 'string'},
                   'steps': {'type': 'integer'}, 'path_length': {'type': ['number', 'null']},
                   'collisions': {'type': 'integer'}, 'sim_time': {'type': ['number', 'null']}},
}
# The shipped layout (share/uhlm_ros/foxglove/ once installed; viz/foxglove/ in a checkout).
LAYOUT_FILE = 'uhlm_graph.json'


class VizUnavailable(RuntimeError):
    """The foxglove-sdk package is not installed (its message says how to install it)."""


class VizError(RuntimeError):
    """The server could not start (e.g. the port is taken)."""


def layout_path():
    """Where the shipped Foxglove layout is: the installed share directory, else the checkout's
    ``viz/foxglove/`` (None when neither has it)."""
    candidates = [os.path.join(share, 'foxglove', LAYOUT_FILE)
                  for share in _bag._share_directories('uhlm_ros')]
    candidates.append(os.path.join(os.path.dirname(__file__), '..', '..', 'viz', 'foxglove',
                                   LAYOUT_FILE))
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    return None


def _sdk():
    try:
        import foxglove
        from foxglove.websocket import Capability
    except ImportError:
        raise VizUnavailable(INSTALL_HINT) from None
    return foxglove, Capability


def require():
    """Raise :class:`VizUnavailable` unless the live view can be served."""
    _sdk()


def path_cdr(sec, nanosec, frame_id, poses):
    """A serialized nav_msgs/msg/Path; ``poses``: (sec, nanosec, (x, y, z), (qx, qy, qz, qw))
    each, all in ``frame_id``."""
    cdr = _bag._Cdr()
    cdr.pack('iI', sec, nanosec, align=4)
    cdr.string(frame_id)
    cdr.pack('I', len(poses), align=4)
    for p_sec, p_nanosec, position, orientation in poses:
        cdr.pack('iI', p_sec, p_nanosec, align=4)
        cdr.string(frame_id)
        for value in tuple(position) + tuple(orientation):
            cdr.pack('d', float(value), align=8)
    return _bag.ENCAPSULATION + bytes(cdr.buf)


class LiveView:
    """A Foxglove WebSocket server on ``host:port`` (0: any free port, see :attr:`port`)."""

    def __init__(self, port=DEFAULT_PORT, host=HOST, name='uhlm_ros', path_topic='/uhlm/path',
                 episodes_topic='/uhlm/episodes', path_source=None):
        foxglove, capability = _sdk()
        self._foxglove = foxglove
        self._context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=int(port),
                                                capabilities=[capability.Time],
                                                context=self._context)
        except Exception as exc:        # the SDK raises its own error types (port in use, ...)
            raise VizError('cannot serve the live view on %s:%s: %s' % (host, port, exc)) \
                from None
        self.host = host
        self.port = self.server.port
        self._channels = {}             # topic -> (Channel, type name)
        self.path_topic, self.episodes_topic = path_topic, episodes_topic
        self._poses = []                # (stamp ns, sec, nanosec, position, orientation)
        self._path_frame = 'odom'
        # The odometry topic the path follows (None: any; with several robots, the first's).
        self.path_source = path_source
        self._path_sent = 0.0
        self.clock = 0                  # sim time (ns) of the latest odometry
        self.closed = False
        self.errors = 0                 # messages the view failed to serve
        self._episodes = foxglove.Channel(episodes_topic, schema=EPISODES_SCHEMA,
                                          message_encoding='json', context=self._context)
        self.channel(path_topic, PATH_TYPE)

    @property
    def url(self):
        return 'ws://%s:%d' % ('localhost' if self.host == HOST else self.host, self.port)

    def channel(self, topic, type_name):
        """Advertise ``topic`` (a ROS 2 type, CDR); idempotent, one type per topic."""
        def advertise():
            fg = self._foxglove
            schema = fg.Schema(name=type_name, encoding='ros2msg',
                               data=_bag.message_definition(type_name).encode('utf-8'))
            return fg.Channel(topic, schema=schema, message_encoding='cdr',
                              context=self._context)
        return _bag.topic_channel(self._channels, topic, type_name, advertise)

    @property
    def topics(self):
        """Every advertised topic."""
        return sorted(list(self._channels) + [self.episodes_topic])

    def write(self, topic, type_name, data, log_time=None):
        """One serialized message (what the bag writer takes; ``log_time`` is ignored: the
        view logs at sim time)."""
        if self.closed:
            return
        try:
            channel = self.channel(topic, type_name)
            if type_name == ODOM_TYPE and self.path_source in (None, topic):
                self._odometry(data)
            channel.log(bytes(data), log_time=self.clock)
        except Exception as exc:        # the view must never stop the run: say so once
            self.errors += 1
            if self.errors == 1:
                print('uhlm-graph: live view: %s on %s (further errors are not shown)'
                      % (exc, topic), file=sys.stderr, flush=True)

    def _odometry(self, data):
        try:
            sec, nanosec, frame, _, position, orientation = _bag.odometry_pose(data)
        except ValueError:
            return                      # not our encoding: logged as it is, no path, no clock
        stamp = sec * 1_000_000_000 + nanosec
        if stamp > self.clock:
            self.clock = stamp
            self.server.broadcast_time(stamp)
        self._path_frame = frame
        self._poses.append((stamp, sec, nanosec, position, orientation))
        del self._poses[:-PATH_POSES]
        channel = self._channels[self.path_topic][0]
        now = time.monotonic()
        if channel.has_sinks() and now - self._path_sent >= PATH_PERIOD:
            self._path_sent = now
            channel.log(path_cdr(sec, nanosec, frame, [p[1:] for p in self._poses]),
                        log_time=self.clock)

    def episode(self, event):
        """An episode event of the sim (:class:`sim_node.records.EpisodeEvent`): a start cuts
        the path at its stamp; an end is one message on the episodes channel."""
        if self.closed:
            return
        try:
            self._episode(event)
        except Exception as exc:        # as in write: never stop the run, say so once
            self.errors += 1
            if self.errors == 1:
                print('uhlm-graph: live view: %s on %s (further errors are not shown)'
                      % (exc, self.episodes_topic), file=sys.stderr, flush=True)

    def _episode(self, event):
        if event.event == 'start':
            self._poses = [p for p in self._poses if p[0] >= event.key]
        elif event.ends_episode:
            def number(value):
                return value if value == value else None    # NaN is not JSON
            self._episodes.log({'episode': event.episode, 'outcome': event.event,
                                'steps': event.steps,
                                'path_length': number(event.path_length),
                                'collisions': event.collisions,
                                'sim_time': number(event.sim_time)}, log_time=self.clock)

    def close(self):
        """Stop the server (idempotent); connected clients are disconnected."""
        if self.closed:
            return
        self.closed = True
        self.server.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
