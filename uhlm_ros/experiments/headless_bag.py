"""The headless runner's bag: ``run_headless(..., bag='run.mcap')`` writes the file uhlm-graph
writes (:mod:`uhlm_ros.graph.bag`'s writer: profile ``ros2``, ``ros2msg`` schemas, ``cdr``
channels, zstd chunks) from the runner's own records, so an experiment cell can be replayed
in Foxglove or with ``ros2 bag play`` like a graph run.

What it holds, per observation, as the nodes would have published it: ``/scan``
(``sensor_msgs/msg/LaserScan``, the float32 ranges the controller saw, the sim's metadata),
``/odom`` (``nav_msgs/msg/Odometry``: pose, the velocity of the step before, zero covariances)
and its ``/tf``, ``/cmd_vel`` (the decision's command, the terminal one's too, as the
controller sends it), ``/award`` (stamp = the judged step), ``/award_components`` and
``/uhlm/steps`` (each decision and learning step, :mod:`uhlm_ros.records`' encoding); per
episode ``/current_goal`` and ``/episode`` (``start`` and the end event). Simplified: no
``/collision`` (the contact point is the sim node's), no ``/uhlm/cluster_markers``; the episode
events lack the sim's ``door.*`` keys; log and publish times are the stamps (sim time), not
arrival times, so a replay runs at sim time.

Pure: the CDR is written here (little-endian XCDR1, the layout rclpy's serializer gives; the
tests compare field for field with rclpy's deserializer), no rclpy.
"""
import math

from uhlm_ros.graph.bag import _Cdr, BagWriter, ENCAPSULATION, tf_from_odometry, TF_TYPE
from uhlm_ros.navigation.award import COMPONENTS_STATUS, components_values
from uhlm_ros.navigation.wire import yaw_to_quaternion
from uhlm_ros.records import Award, Decision, EPISODE_STATUS, EpisodeEvent, Learned

ODOM_FRAME, BASE_FRAME = 'odom', 'base_link'
OK, WARN = 0, 1
# (topic, type) of every channel, registered when the file is opened.
TOPICS = (
    ('/scan', 'sensor_msgs/msg/LaserScan'),
    ('/odom', 'nav_msgs/msg/Odometry'),
    ('/tf', TF_TYPE),
    ('/cmd_vel', 'geometry_msgs/msg/Twist'),
    ('/award', 'geometry_msgs/msg/Vector3Stamped'),
    ('/award_components', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/uhlm/steps', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/episode', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/current_goal', 'geometry_msgs/msg/PoseStamped'),
)
TYPES = dict(TOPICS)


def _stamp(key):
    return divmod(int(key), 1_000_000_000)


def _header(cdr, key, frame_id):
    cdr.pack('iI', *_stamp(key), align=4)
    cdr.string(frame_id)


def _done(cdr):
    cdr.align(4)            # rclpy's serializer ends a payload on a 4-byte boundary (zeros)
    return ENCAPSULATION + bytes(cdr.buf)


def _doubles(cdr, values):
    for v in values:
        cdr.pack('d', float(v), align=8)


def laser_scan_cdr(key, ranges, angle_min, angle_increment, range_min, range_max, scan_time):
    """sensor_msgs/msg/LaserScan as the sim publishes it (frame base_link, no intensities)."""
    cdr = _Cdr()
    _header(cdr, key, BASE_FRAME)
    n = len(ranges)
    angle_max = angle_min + (n - 1) * angle_increment
    cdr.pack('7f', angle_min, angle_max, angle_increment, 0.0, scan_time, range_min,
             range_max, align=4)
    cdr.pack('I', n, align=4)
    cdr.pack('%df' % n, *[float(r) for r in ranges], align=4)
    cdr.pack('I', 0, align=4)
    return _done(cdr)


def odometry_cdr(key, x, y, yaw, linear, angular):
    """nav_msgs/msg/Odometry: odom -> base_link, the pose, the twist in base_link."""
    cdr = _Cdr()
    _header(cdr, key, ODOM_FRAME)
    cdr.string(BASE_FRAME)
    _doubles(cdr, (x, y, 0.0) + tuple(yaw_to_quaternion(yaw)) + (0.0,) * 36)
    _doubles(cdr, (linear, 0.0, 0.0, 0.0, 0.0, angular) + (0.0,) * 36)
    return _done(cdr)


def twist_cdr(linear, angular):
    """geometry_msgs/msg/Twist as the controller publishes it (a non-finite value as 0)."""
    cdr = _Cdr()
    fix = [v if math.isfinite(v) else 0.0 for v in (float(linear), float(angular))]
    _doubles(cdr, (fix[0], 0.0, 0.0, 0.0, 0.0, fix[1]))
    return _done(cdr)


def vector3_stamped_cdr(key, frame_id, vector):
    cdr = _Cdr()
    _header(cdr, key, frame_id)
    _doubles(cdr, vector)
    return _done(cdr)


def pose_stamped_cdr(key, x, y):
    """geometry_msgs/msg/PoseStamped in odom, identity orientation (the sim's goal)."""
    cdr = _Cdr()
    _header(cdr, key, ODOM_FRAME)
    _doubles(cdr, (x, y, 0.0, 0.0, 0.0, 0.0, 1.0))
    return _done(cdr)


def diagnostic_array_cdr(key, frame_id, statuses):
    """diagnostic_msgs/msg/DiagnosticArray; ``statuses``: (level, name, message, hardware_id,
    [(key, value), ...]) each."""
    cdr = _Cdr()
    _header(cdr, key, frame_id)
    cdr.pack('I', len(statuses), align=4)
    for level, name, message, hardware_id, values in statuses:
        cdr.pack('B', level)
        for text in (name, message, hardware_id):
            cdr.string(text)
        cdr.pack('I', len(values), align=4)
        for k, v in values:
            cdr.string(k)
            cdr.string(v)
    return _done(cdr)


class HeadlessBag:
    """run.mcap of one headless run, written step by step (see the module docstring)."""

    def __init__(self, path, world):
        self.writer = BagWriter(path)
        self.world = world
        self.episodes_ended = 0
        try:
            for topic, type_name in TOPICS:
                self.writer.channel(topic, type_name)
        except Exception:
            self.writer.close()
            raise

    def _write(self, topic, data, key):
        self.writer.write(topic, TYPES[topic], data, key)

    def _event(self, key, event, state):
        episode, steps, collisions, path_length, (x, y, yaw) = state
        record = EpisodeEvent(key=key, event=event, episode=episode, steps=steps,
                              sim_time=key * 1e-9, collisions=collisions,
                              path_length=path_length, x=x, y=y, yaw=yaw,
                              world=self.world.spec.name, episodes_ended=self.episodes_ended)
        level = OK if event in ('start', 'goal', 'finished') else WARN
        self._write('/episode', diagnostic_array_cdr(
            key, '', [(level, EPISODE_STATUS, event, 'sim_node', record.values())]), key)

    def _steps(self, key, name, values):
        self._write('/uhlm/steps', diagnostic_array_cdr(
            key, ODOM_FRAME, [(OK, name, '', 'uhlm_ros', values)]), key)

    def before_step(self):
        """Call before each step of the loop: the world's pose and velocity now are those of
        the observation the step begins with (the sim's odometry)."""
        w = self.world
        self._pending = (w.steps == 0, tuple(w.velocity), tuple(w.goal), (
            w.episode, w.steps, w.collisions, float(w.path_length), tuple(w.pose)))

    def step(self, step, scan_meta, scan_time):
        """What the loop did: the sim's messages of the observation (goal and start event
        first at an episode's first, the end event before the terminal one), the critic's
        award of k-1, the controller's learning step, decision and command."""
        obs, d = step.observation, step.decision
        first, velocity, goal, state = self._pending
        x, y, yaw = state[-1]
        key = obs.key
        if first:
            self._write('/current_goal', pose_stamped_cdr(key, *goal), key)
            self._event(key, 'start', state)
        if obs.done:                    # no command after it: the world has not moved
            self.episodes_ended += 1
            self._event(key, self.world.outcome, state)
        self._write('/scan', laser_scan_cdr(key, obs.ranges, scan_meta[0], scan_meta[1],
                                            scan_meta[2], scan_meta[3], scan_time), key)
        odom = odometry_cdr(key, x, y, yaw, *velocity)
        self._write('/odom', odom, key)
        self._write('/tf', tf_from_odometry(odom), key)
        award = obs.award
        if award is not None:
            vector = Award(award.key, award.value, award.progress, award.visible).vector()
            self._write('/award', vector3_stamped_cdr(award.key, ODOM_FRAME, vector), key)
            if award.components is not None:
                self._write('/award_components', diagnostic_array_cdr(
                    award.key, ODOM_FRAME, [(OK, COMPONENTS_STATUS, '', '',
                                             components_values(award))]), key)
            if step.learned is not None:
                learned = Learned.from_step(step.learned, step.clusters)
                self._steps(learned.key, Learned.STATUS, learned.values())
        record = Decision(key, d.mode, d.action, d.linear, d.angular, *obs.pose, step.clusters,
                          step.vigilance, tuple(d.outputs) if d.outputs is not None else ())
        self._steps(key, Decision.STATUS, record.values())
        self._write('/cmd_vel', twist_cdr(d.linear, d.angular), key)

    def close(self):
        self.writer.close()

    def info(self):
        return self.writer.info()
