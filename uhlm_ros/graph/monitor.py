"""A plain Python API over a running graph, in the manner of nav2_simple_commander's
``BasicNavigator``: usable from uhlm-graph, a script or a notebook.

Start the nodes (``uhlm-graph``, or ``ros2 run`` in three terminals with ``paused:=true`` on the
sim), then::

    from uhlm_ros.graph import GraphMonitor

    with GraphMonitor(namespace='/robot1', domain_id=140) as graph:
        missing = graph.wait_until_ready(timeout=30.0)   # [] once the loop is connected
        assert not missing, missing
        graph.set_paused(False)                         # the sim starts stepping
        graph.set_goal(5.0, 15.0)                       # like RViz's 2D Goal Pose
        ends = graph.wait_for_episodes(3, timeout=300.0)
        print([(e.episode, e.event, e.steps) for e in ends])
        graph.set_paused(True)
        print(graph.save_model())                       # (True, 'saved 12 clusters to ...')
        graph.record().write('runs/by-hand')            # steps.csv, episodes.csv, summary.json

Every record is decoded with :mod:`uhlm_ros.records`. The monitor subscribes ``episode`` and
``uhlm/steps`` and ``award`` with deep reliable readers; it must be matched before the sim is
un-paused to hear every record (they are volatile), which :meth:`wait_until_ready` ensures.
All rclpy use is inside this class; nothing here parses command lines.

With a bag (``GraphMonitor(bag='run.mcap')`` or :meth:`GraphMonitor.start_bag`), the monitor
also records every message of the graph's topics (:data:`BAG_TOPICS`, under their resolved
names) into an MCAP file (:mod:`.bag`), with ``/tf`` (odom -> base_link) made from the odometry.

Several robots in one sim (``GraphMonitor(layouts=[...])``, one
:class:`~uhlm_ros.graph.supervision.GraphLayout` per robot): the monitor hears each robot's
records apart (:meth:`GraphMonitor.records`); an episode has ended once every robot has ended
it (:meth:`GraphMonitor.ended`). The one-robot properties (``events``, ``decisions``, ``goal``,
:meth:`GraphMonitor.record` ...) are the first robot's.
"""
import bisect
import math
import os
import time

from sim_node.executors import create_executor, DEFAULT_EXECUTOR
from uhlm_ros.graph.supervision import GraphLayout
from uhlm_ros.records import Award, Decision, decode_status, EPISODE_STATUS, Learned
from uhlm_ros.runlog import RunRecorder


# Once the monitor sees every endpoint of the loop, it still cannot see whether the nodes'
# endpoints have matched one another (sim -> critic and controller, critic -> controller), so
# it spins this long more, in full (a single spin_once returns at the first callback, e.g. a
# latched goal, so the settle it was meant to be could shrink to nothing).
SETTLE = 0.5
# What the bag records: (publishing node, topic as it names it, message type as
# 'pkg/msg/Type', latched). The names are resolved with the graph's layout.
BAG_TOPICS = (
    ('sim_node', 'scan', 'sensor_msgs/msg/LaserScan', False),
    ('sim_node', 'odom', 'nav_msgs/msg/Odometry', False),
    ('controller_node', 'cmd_vel', 'geometry_msgs/msg/Twist', False),
    ('critic_node', 'award', 'geometry_msgs/msg/Vector3Stamped', False),
    ('critic_node', 'award_components', 'diagnostic_msgs/msg/DiagnosticArray', False),
    ('controller_node', 'uhlm/steps', 'diagnostic_msgs/msg/DiagnosticArray', False),
    ('sim_node', 'episode', 'diagnostic_msgs/msg/DiagnosticArray', True),
    ('sim_node', 'collision', 'geometry_msgs/msg/PointStamped', False),
    ('sim_node', 'current_goal', 'geometry_msgs/msg/PoseStamped', True),
    ('controller_node', 'uhlm/cluster_markers', 'visualization_msgs/msg/MarkerArray', True),
)
# tf is one global tree by convention (rosbag2, RViz and Foxglove look for /tf), so the bag's
# transforms go there under any namespace.
TF_TOPIC = '/tf'


class _Ear:
    """What the monitor hears of one robot: its layout, readers and records."""

    def __init__(self, layout):
        self.layout = layout
        self.name = layout.robot
        self.events = []           # (EpisodeEvent, wall time it arrived)
        self.decisions, self.learned, self.awards, self.components = [], [], [], []
        self.raw_steps, self.raw_awards, self.raw_components = [], [], []
        self.goal = None
        self.subs = {}

    def forget(self):
        self.events = []
        self.decisions, self.learned, self.awards, self.components = [], [], [], []
        self.raw_steps, self.raw_awards, self.raw_components = [], [], []

    def ended(self):
        return [e for e, _ in self.events if e.ends_episode]

    def take(self):
        """Decode the records received since the last call."""
        from uhlm_ros.navigation.award import components_from_values, COMPONENTS_STATUS
        from uhlm_ros.navigation.wire import stamp_key
        raw, self.raw_steps = self.raw_steps, []
        for msg in raw:
            for record in _decode(msg):
                if isinstance(record, Decision):
                    self.decisions.append(record)
                elif isinstance(record, Learned):
                    self.learned.append(record)
        raw, self.raw_awards = self.raw_awards, []
        for msg in raw:
            v = msg.vector
            try:
                self.awards.append(Award.from_vector(stamp_key(msg.header.stamp), v.x, v.y,
                                                     v.z))
            except ValueError:
                pass                # the controller refuses it too; nothing to record
        raw, self.raw_components = self.raw_components, []
        for msg in raw:
            for status in msg.status:
                if status.name == COMPONENTS_STATUS:
                    comps = components_from_values({kv.key: kv.value for kv in status.values})
                    if comps is not None:
                        self.components.append((stamp_key(msg.header.stamp), comps))

    def arrived(self):
        return len(self.raw_steps) + len(self.raw_awards) + len(self.events) + \
            len(self.raw_components)

    def record(self):
        return record_run(self.events, self.decisions, self.learned, self.awards, self.goal,
                          self.components)


def _ears(attr, doc, take=True):
    """A property of the first robot's records (with ``take``, every record received so far
    taken first; without, one its callbacks keep up to date)."""
    def get(self):
        if take:
            self._take()
        return getattr(self._ear, attr)
    return property(get, doc=doc)


class GraphMonitor:
    """Readiness, control and the run record of one graph (sim, critic, controller; or one sim
    and a critic and a controller per robot)."""

    ears = ()       # one _Ear per robot, set by __init__

    def __init__(self, namespace='', domain_id=None, remaps=(), layout=None,
                 node_name='uhlm_graph', executor=DEFAULT_EXECUTOR, bag=None, layouts=None):
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, Vector3Stamped
        from std_srvs.srv import SetBool, Trigger

        from sim_node.qos import (GOAL_INPUT, LATCHED_1, MONITOR_EVENTS, MONITOR_RECORDS,
                                  quiet_reader)

        if layouts is None:
            layouts = [layout if layout is not None else GraphLayout(namespace, remaps)]
        self.layouts = list(layouts)
        self.layout = self.layouts[0]
        self.domain_id = domain_id
        lay = self.layout
        self.rclpy = rclpy
        self.context = rclpy.Context()
        # No command-line arguments (they are uhlm-graph's) and no signal handlers (the caller
        # decides what Ctrl-C means; rclpy's would shut this context down under our feet).
        rclpy.init(args=[], context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(node_name, namespace=lay.namespace or None,
                                      context=self.context)
        self.executor = create_executor(executor, context=self.context)
        self.executor.add_node(self.node)
        self.ears = [_Ear(layout) for layout in self.layouts]
        self._ear = self.ears[0]
        self.cancelled = False
        n = self.node
        self._subs = {}
        for ear in self.ears:
            lay = ear.layout
            ear.subs = {
                lay.resolve('sim_node', 'episode'): n.create_subscription(
                    DiagnosticArray, lay.resolve('sim_node', 'episode'),
                    lambda msg, ear=ear: self._on_status(ear, msg), MONITOR_EVENTS,
                    event_callbacks=quiet_reader()),
                lay.resolve('controller_node', 'uhlm/steps'): n.create_subscription(
                    DiagnosticArray, lay.resolve('controller_node', 'uhlm/steps'),
                    lambda msg, ear=ear: self._on_status(ear, msg), MONITOR_RECORDS,
                    event_callbacks=quiet_reader()),
                lay.resolve('critic_node', 'award'): n.create_subscription(
                    Vector3Stamped, lay.resolve('critic_node', 'award'),
                    lambda msg, ear=ear: ear.raw_awards.append(msg), MONITOR_RECORDS,
                    event_callbacks=quiet_reader()),
                lay.resolve('critic_node', 'award_components'): n.create_subscription(
                    DiagnosticArray, lay.resolve('critic_node', 'award_components'),
                    lambda msg, ear=ear: ear.raw_components.append(msg), MONITOR_RECORDS,
                    event_callbacks=quiet_reader()),
                lay.resolve('sim_node', 'current_goal'): n.create_subscription(
                    PoseStamped, lay.resolve('sim_node', 'current_goal'),
                    lambda msg, ear=ear: self._on_goal(ear, msg), LATCHED_1),
            }
            self._subs.update(ear.subs)
            ear.goal_pub = n.create_publisher(PoseStamped, lay.resolve('sim_node', 'goal_pose'),
                                              GOAL_INPUT)
            ear.save = n.create_client(Trigger, lay.resolve('controller_node', '~/save_model'))
        self._pause = n.create_client(SetBool, self.layout.resolve('sim_node', '~/set_paused'))
        self._next = n.create_client(Trigger, self.layout.resolve('sim_node', '~/next_episode'))
        self._SetBool, self._Trigger, self._PoseStamped = SetBool, Trigger, PoseStamped
        self.bag = None            # the BagWriter, once start_bag is called
        self.live = None           # the LiveView (.foxglove), once start_live is called
        self._sinks = []           # what the raw readers feed: the bag, the live view
        self._bag_subs = {}
        self._bag_heard = 0
        if bag is not None:
            self.start_bag(bag)

    # -- the bag -----------------------------------------------------------------------------
    def start_bag(self, path):
        """Record the graph's topics into the MCAP file ``path`` from now on.

        Raw readers (no deserialisation), reliable like the monitor's others, transient local
        on the latched topics so the goal and the markers in force are in the bag too.
        """
        from uhlm_ros.graph.bag import BagWriter
        if self.bag is not None:
            raise RuntimeError('the bag is already started: %s' % self.bag.path)
        from uhlm_ros.graph.bag import TF_TYPE
        bag = BagWriter(path)
        # Every channel (and so every schema, from the .msg files) registered now: a missing
        # definition fails here, before the nodes start, not in a callback mid-run; and it
        # leaves no half-written file behind.
        try:
            bag.channel(TF_TOPIC, TF_TYPE)
            for topic, _, type_name, _ in self._raw_topics():
                bag.channel(topic, type_name)
        except Exception:
            bag.close()
            os.remove(path)
            raise
        self.bag = bag
        self._add_sink(bag)

    def start_live(self, port, host=None):
        """Serve the graph's topics and /tf over the Foxglove WebSocket protocol on
        ``host:port`` (:mod:`.foxglove`; localhost by default) from now on; returns the
        LiveView. VizUnavailable without the [viz] extra, VizError when the port is taken."""
        from uhlm_ros.graph.bag import TF_TYPE
        from uhlm_ros.graph.foxglove import HOST, LiveView
        if self.live is not None:
            raise RuntimeError('the live view already runs on port %d' % self.live.port)
        lay = self.layout
        # With several robots the path and the episodes channel follow the first robot.
        view = LiveView(port, host or HOST, path_topic=lay.resolve('sim_node', 'uhlm/path'),
                        episodes_topic=lay.resolve('sim_node', 'uhlm/episodes'),
                        path_source=lay.resolve('sim_node', 'odom') if len(self.layouts) > 1
                        else None)
        try:                        # every channel advertised now (a missing .msg fails here)
            view.channel(TF_TOPIC, TF_TYPE)
            for topic, _, type_name, _ in self._raw_topics():
                view.channel(topic, type_name)
        except Exception:
            view.close()
            raise
        self.live = view
        self._add_sink(view)
        return view

    def _raw_topics(self):
        """(resolved topic, name, type, latched) the raw readers take: each robot's (one robot:
        the graph's) BAG_TOPICS."""
        return [(layout.resolve(node, name), name, type_name, latched)
                for layout in self.layouts for node, name, type_name, latched in BAG_TOPICS]

    def _add_sink(self, sink):
        """Feed ``sink`` (write(topic, type name, data, log time)) from the raw readers,
        created at the first sink."""
        self._sinks.append(sink)
        if self._bag_subs:
            return
        import importlib

        from sim_node.qos import MONITOR_EVENTS, MONITOR_RECORDS, quiet_reader
        for topic, name, type_name, latched in self._raw_topics():
            package, _, cls = type_name.split('/')
            msg_type = getattr(importlib.import_module(package + '.msg'), cls)
            callback = (lambda data, topic=topic: self._bag_odom(topic, data)) \
                if name == 'odom' else (lambda data, topic=topic, type_name=type_name:
                                        self._bag_write(topic, type_name, data))
            self._bag_subs[topic] = self.node.create_subscription(
                msg_type, topic, callback, MONITOR_EVENTS if latched else MONITOR_RECORDS,
                event_callbacks=quiet_reader(), raw=True)

    def _bag_write(self, topic, type_name, data, now=None):
        self._bag_heard += 1
        now = time.time_ns() if now is None else now
        for sink in self._sinks:
            sink.write(topic, type_name, data, now)

    def _bag_odom(self, topic, data):
        from uhlm_ros.graph.bag import tf_from_odometry, TF_TYPE
        now = time.time_ns()
        self._bag_write(topic, 'nav_msgs/msg/Odometry', data, now)
        try:
            tf = tf_from_odometry(data)
        except ValueError:
            return                  # not our odometry's encoding: the message alone is kept
        for sink in self._sinks:
            sink.write(TF_TOPIC, TF_TYPE, tf, now)

    def bag_info(self):
        """{path, bytes, messages} of the bag (after :meth:`close`, its final size), or None."""
        return None if self.bag is None else self.bag.info()

    # -- callbacks ---------------------------------------------------------------------------
    def _on_status(self, ear, msg):
        # Keep the message; decode when asked (off the loop's critical path: the monitor shares
        # the CPU with the nodes). Episode events are few and decoded at once.
        if msg.status and msg.status[0].name == EPISODE_STATUS:
            records = _decode(msg)
            ear.events.extend((record, time.monotonic()) for record in records)
            for record in records if self.live is not None and ear is self._ear else ():
                self.live.episode(record)
        else:
            ear.raw_steps.append(msg)

    def _take(self):
        """Decode the records received since the last call."""
        for ear in self.ears:
            ear.take()

    decisions = _ears('decisions', 'Every :class:`~uhlm_ros.records.Decision` heard so far.')
    learned = _ears('learned', 'Every :class:`~uhlm_ros.records.Learned` heard so far.')
    components = _ears('components', "Every (stamp key, {component: value}) of the critic's "
                       'award_components heard.')
    awards = _ears('awards', 'Every :class:`~uhlm_ros.records.Award` heard so far.')

    events = _ears('events', '(EpisodeEvent, wall time it arrived) of every episode event '
                   'heard so far.', take=False)
    goal = _ears('goal', 'The (x, y) of the goal in force, from current_goal (None before it is '
                 'heard).', take=False)

    def _on_goal(self, ear, msg):
        ear.goal = (msg.pose.position.x, msg.pose.position.y)

    # -- waiting -----------------------------------------------------------------------------
    def cancel(self):
        """Make every wait return at once (safe from a signal handler)."""
        self.cancelled = True

    def spin(self, seconds):
        """Wait up to ``seconds`` for work, then take everything that is ready."""
        self.executor.spin_once(timeout_sec=seconds)
        for _ in range(1000):
            before = self._arrived()
            self.executor.spin_once(timeout_sec=0.0)
            if self._arrived() == before:
                break

    def spin_for(self, seconds):
        """Spin for ``seconds`` in full (or until :meth:`cancel`)."""
        until = time.monotonic() + seconds
        while not self.cancelled and time.monotonic() < until:
            self.spin(min(0.1, max(0.0, until - time.monotonic())))

    def _arrived(self):
        """How many messages the callbacks have kept (a spin that adds none found no work)."""
        return sum(ear.arrived() for ear in self.ears) + self._bag_heard

    def missing(self):
        """What the loop still lacks: a list of 'topic: have/need' strings ([] when ready)."""
        out = []
        need = self._expected()
        for topic in list(self._subs) + list(self._bag_subs):    # our own readers count too
            need.setdefault(topic, [0, 0])[1] += 1
        for topic, (pubs, subs) in sorted(need.items()):
            have_p = self.node.count_publishers(topic)
            have_s = self.node.count_subscribers(topic)
            if have_p < pubs or have_s < subs:
                out.append('%s: %d/%d publishers, %d/%d subscribers'
                           % (topic, have_p, pubs, have_s, subs))
        for topic, sub in list(self._subs.items()) + list(self._bag_subs.items()):
            if sub.get_publisher_count() < 1:    # matched, not only discovered
                out.append('%s: not matched yet' % topic)
        out += self._absent_endpoints()
        if not self._pause.service_is_ready():
            out.append('%s: service not ready' % self._pause.srv_name)
        for ear in self.ears:
            if ear.goal is None:
                out.append('%s: no goal received yet' % ear.layout.resolve('sim_node',
                                                                           'current_goal'))
        return out

    def _absent_endpoints(self):
        """'topic: no publisher of /ns/node' for each endpoint of the loop not discovered
        under its own node's name (each robot's): the counts alone would take an outsider's
        endpoint (an idle ``ros2 topic pub award ...``, a second tool) for the critic's."""
        from uhlm_ros.graph.supervision import LOOP
        found, out = {}, []
        for lay in self.layouts:
            for node, topic, role in LOOP:
                name = lay.resolve(node, topic)
                if (name, role) not in found:
                    get = self.node.get_publishers_info_by_topic if role == 'pub' else \
                        self.node.get_subscriptions_info_by_topic
                    found[name, role] = {(i.node_name, i.node_namespace.rstrip('/'))
                                         for i in get(name)}
                if (node, lay.node_namespace(node)) not in found[name, role]:
                    out.append('%s: no %s of %s yet' % (
                        name, 'publisher' if role == 'pub' else 'subscriber',
                        lay.node_name(node)))
        return out

    def _expected(self):
        """{resolved topic: [publishers, subscribers]} the loop needs: each robot's layout's,
        with the one sim's endpoints shared by the robots (its /clock) counted once."""
        from uhlm_ros.graph.supervision import LOOP
        endpoints = {(layout.node_name(node), layout.resolve(node, topic), role)
                     for layout in self.layouts for node, topic, role in LOOP}
        need = {}
        for _, topic, role in endpoints:
            counts = need.setdefault(topic, [0, 0])
            counts[0 if role == 'pub' else 1] += 1
        return need

    def _node_names(self):
        """{run key (GraphLayout.key): fully qualified name} of every node of the graph."""
        from uhlm_ros.graph.supervision import NODES
        return {layout.key(n): layout.node_name(n) for layout in self.layouts for n in NODES}

    def _our_names_seen(self):
        names = ['%s/%s' % (ns.rstrip('/'), n) for n, ns in
                 self.node.get_node_names_and_namespaces()]
        return {fqn: names.count(fqn) for fqn in self._node_names().values()}

    def nodes_present(self, seconds=0.5):
        """This graph's node names already in the domain, listening up to ``seconds``.

        Call it before starting the nodes: anything found belongs to someone else.
        """
        deadline = time.monotonic() + seconds
        while True:
            found = sorted(n for n, k in self._our_names_seen().items() if k)
            if found or self.cancelled or time.monotonic() >= deadline:
                return found
            self.executor.spin_once(timeout_sec=0.05)

    def duplicate_nodes(self, ignore=()):
        """This graph's node names that more than one node in the domain carries.

        Two graphs on one ROS_DOMAIN_ID and namespace cross-talk: each one's monitor would count
        the other's episodes. ROS 2 itself only warns about duplicate names; uhlm-graph refuses.
        ``ignore``: nodes (e.g. 'controller_node') not to check, such as one just restarted (a
        killed process's participant stays in the graph until its DDS lease runs out).
        """
        fqn = self._node_names()
        skip = {fqn.get(n, n) for n in ignore}
        return sorted(n for n, k in self._our_names_seen().items() if k > 1 and n not in skip)

    def endpoints_of(self, node):
        """The gids of the endpoints ``node`` (e.g. 'controller_node', or its run key such as
        'robot1/controller_node') has on the loop's topics as this monitor has discovered them
        (a killed process's stay until their lease runs out: a restarted node's are told apart
        by being new)."""
        from uhlm_ros.graph.supervision import LOOP
        lay = self.layout
        for layout in self.layouts:
            if node.startswith(layout.robot + '/') and layout.robot:
                lay, node = layout, node[len(layout.robot) + 1:]
        found = set()
        for name, topic, role in LOOP:
            if name != node:
                continue
            get = self.node.get_publishers_info_by_topic if role == 'pub' else \
                self.node.get_subscriptions_info_by_topic
            for info in get(lay.resolve(node, topic)):
                if info.node_name == node and \
                        info.node_namespace.rstrip('/') == lay.node_namespace(node):
                    found.add((role, bytes(info.endpoint_gid)))
        return found

    def wait_until_ready(self, timeout=60.0, check=None, pending=None):
        """Spin until :meth:`missing` is empty; return what is still missing ([] = ready).

        ``check()`` may return a reason to give up early (e.g. a node process died);
        ``pending()`` may return more of what is missing (e.g. nodes whose process has not
        said it runs: endpoints of the same names elsewhere in the domain must not count).
        """
        deadline = time.monotonic() + timeout
        while not self.cancelled:
            missing = (list(pending()) if pending is not None else []) + self.missing()
            if not missing:      # let the nodes' endpoints finish matching each other
                settle_until = time.monotonic() + SETTLE
                while not self.cancelled and time.monotonic() < settle_until:
                    self.spin(min(0.1, max(0.0, settle_until - time.monotonic())))
                return [] if not self.cancelled else ['cancelled']
            reason = check() if check is not None else ''
            if reason or time.monotonic() > deadline:
                return [reason] if reason else missing
            self.spin(0.1)
        return ['cancelled']

    def ended(self):
        """Episode events that end an episode, in arrival order. With several robots an
        episode has ended once every robot has ended it: one event per such episode (the
        robot's that ended it last), in episode order."""
        if len(self.ears) == 1:
            return self._ear.ended()
        by_robot = [{e.episode: e for e in ear.ended()} for ear in self.ears]
        common = set(by_robot[0]).intersection(*by_robot[1:])
        return [max((ends[k] for ends in by_robot), key=lambda e: e.key) for k in sorted(common)]

    def wait_for_episodes(self, n, timeout=900.0, on_end=None, check=None):
        """Spin until ``n`` episodes have ended (or timeout, ``check()`` or :meth:`cancel`).

        ``on_end(event)`` is called once per episode end as it arrives. Returns the end events.
        """
        deadline = time.monotonic() + timeout
        seen = 0
        while not self.cancelled:
            ends = self.ended()
            while seen < len(ends):
                if on_end is not None:
                    on_end(ends[seen])
                seen += 1
            if seen >= n or time.monotonic() > deadline or (check is not None and check()):
                break
            self.spin(0.1)
        return self.ended()

    def settle(self, timeout=5.0):
        """Wait until the decision record of every episode end has arrived, and the award of
        the step before it (the critic judges that step from the terminal observation, so on a
        loaded machine its award can come well after the end event)."""
        # An aborted episode's last observation may have gone undecided (the controller that
        # died with it, --respawn): nothing to wait for there.
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(self._settled(ends, decisions, awards)
                   for ends, decisions, awards in self._robot_records()):
                break
            self.spin(0.05)
        self.spin(0.1)

    def _robot_records(self):
        """(end events, decisions, awards) of each robot (one robot: the properties')."""
        if len(self.ears) <= 1:
            return [(self.ended(), self.decisions, self.awards)]
        self._take()
        return [(ear.ended(), ear.decisions, ear.awards) for ear in self.ears]

    @staticmethod
    def _settled(ended, decisions, awards):
        ends = {e.key for e in ended if e.event != 'aborted'}
        keys = sorted(d.key for d in decisions)
        if not ends <= set(keys):
            return False
        last = {keys[i - 1] for i, k in enumerate(keys) if k in ends and i > 0}
        return last <= {a.key for a in awards}

    # -- control -----------------------------------------------------------------------------
    def _call(self, client, request, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                return None
            self.spin(0.05)
        future = client.call_async(request)
        while not future.done() and time.monotonic() < deadline:
            self.spin(0.05)
        return future.result() if future.done() else None

    def set_paused(self, paused):
        """Pause or run the sim; True on success, None when the sim did not answer."""
        res = self._call(self._pause, self._SetBool.Request(data=bool(paused)))
        return None if res is None else bool(res.success)

    def next_episode(self):
        """End the running episode (aborted) and start the next one."""
        res = self._call(self._next, self._Trigger.Request())
        return None if res is None else bool(res.success)

    def save_model(self, timeout=20.0):
        """Ask the controller (each robot's) to save; (ok, message), or None when one did not
        answer (with several robots: ok if every one saved, their messages joined by '; ')."""
        answers = []
        for ear in self.ears:
            res = self._call(ear.save, self._Trigger.Request(), timeout)
            if res is None:
                return None
            answers.append((bool(res.success), ('%s: %s' % (ear.name, res.message))
                            if ear.name else res.message))
        return all(ok for ok, _ in answers), '; '.join(text for _, text in answers)

    def set_goal(self, x, y, robot=None):
        """Publish a new goal on goal_pose (volatile, like RViz's 2D Goal Pose tool); ``robot``:
        whose (by name; default the first)."""
        ear = self._ear if robot is None else self._robot_ear(robot)
        msg = self._PoseStamped()
        msg.header.frame_id = ear.layout.robot + '/odom' if ear.layout.robot else 'odom'
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation.w = 1.0
        ear.goal_pub.publish(msg)

    def _robot_ear(self, name):
        for ear in self.ears:
            if ear.name == name:
                return ear
        raise ValueError('no robot %r in this graph (robots: %s)'
                         % (name, ', '.join(ear.name for ear in self.ears)))

    # -- the record --------------------------------------------------------------------------
    def forget(self):
        """Drop every record heard so far (uhlm-graph: before it un-pauses its own sim, what
        arrived can only be another graph's)."""
        self.spin(0.0)
        for ear in self.ears:
            ear.forget()

    def record(self):
        """A RunRecorder filled from what the monitor heard (episodes assigned by start stamps;
        the first robot's with several)."""
        self._take()
        return self._ear.record()

    def records(self):
        """[(robot name, RunRecorder)] of every robot ('' for the one robot of a graph)."""
        self._take()
        return [(ear.name, ear.record()) for ear in self.ears]

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
        if self.bag is not None:
            self.bag.close()
        if self.live is not None:
            self.live.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _decode(msg):
    """The records of one DiagnosticArray (unknown statuses are skipped)."""
    from uhlm_ros.navigation.wire import stamp_key
    key = stamp_key(msg.header.stamp)
    out = []
    for status in msg.status:
        record = decode_status(status.name, status.message, key,
                               {kv.key: kv.value for kv in status.values})
        if record is not None:
            out.append(record)
    return out


def record_run(events, decisions, learned, awards, goal, components=()):
    """Assemble a :class:`RunRecorder` from decoded records; ``events``: (EpisodeEvent, wall);
    ``components``: (stamp key, {component: value}) of the critic's award_components."""
    rec = RunRecorder()
    starts = sorted((e.key, e.episode) for e, _ in events if e.event == 'start')
    start_keys = [k for k, _ in starts]
    start_wall = {e.episode: t for e, t in events if e.event == 'start'}

    def episode_of(key):
        i = bisect.bisect_right(start_keys, key) - 1
        return starts[i][1] if i >= 0 else None

    # The sim discards the command answering an episode's last observation.
    terminal = {e.key for e, _ in events if e.ends_episode}
    counters = {}
    for d in sorted(decisions, key=lambda d: d.key):
        episode = episode_of(d.key)
        if episode is None:
            continue
        step = counters.get(episode, 0)
        counters[episode] = step + 1
        rec.add_decision(d.as_terminal() if d.key in terminal else d, episode, step)
    for a in awards:
        if a.key in rec.steps:
            rec.add_award(a)
    for key, comps in components:
        if key in rec.steps:
            rec.add_components(comps)
    for item in learned:
        if item.key in rec.steps:
            rec.add_learned(item)
    clusters = 0
    for e, wall in sorted(events, key=lambda ew: ew[0].key):
        if not e.ends_episode:
            continue
        rows = rec.episode_rows(e.episode)
        if rows:
            clusters = max([clusters] + [int(r['clusters']) for r in rows if r['clusters'] != ''])
        learned_here = [item.clusters for item in learned if episode_of(item.key) == e.episode]
        if learned_here:
            clusters = max(clusters, max(learned_here))
        rec.episode_end(e.episode, e.event, e.steps, e.sim_time, e.path_length, e.collisions,
                        goal or (math.nan, math.nan),
                        wall_time=wall - start_wall.get(e.episode, wall), clusters_total=clusters)
    return rec
