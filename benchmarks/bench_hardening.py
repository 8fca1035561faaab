"""Hardening figures of the nodes: the cost of one model save at 100 and 1,000
clusters, the stale-input stop latency, and the critic's RSS over a soak of oversized scans.

    .venv/bin/python benchmarks/bench_hardening.py [--only save,stale,soak] [--trials 10]
        [--soak 100000] [--oversized scan|odom] [--domain-id 184]

Each part prints its figures side by side with the target as a ratio (figure / target).
"""
import argparse
import array
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from uhlm_ros.graph.supervision import stop_process

SAVE_PERIOD = 5.0            # s, the default save_period
STALE_TARGET = 0.5           # s, the stale-input stop latency target
SOAK_RANGES = 100_000        # ranges per oversized scan
# The critic's scan reader keeps at most SENSOR_DEEP.depth (50) samples, at the largest size
# seen: growth beyond that bound (50 x 0.4 MB) would be a leak.
RSS_GROWTH_TARGET = 50 * SOAK_RANGES * 4 / 1e6


def learner_with(n_clusters, seed=0):
    """An mlp_art_rl learner holding exactly ``n_clusters`` clusters (random inputs)."""
    from uhlm_ros.navigation.features import N_FEATURES
    from uhlm_ros.learners import make as make_learner
    learner = make_learner('mlp_art_rl', seed=seed, ignore_unknown=True, vigilance=1e-6)
    rng = np.random.default_rng(seed)
    for i in range(20 * n_clusters):          # bounded: an award rule change cannot hang it
        if learner.n_clusters >= n_clusters:
            break
        x = rng.random(N_FEATURES)
        learner.predict(x)
        learner.learn(x, 1 if i % 2 else -1)
    assert learner.n_clusters == n_clusters, learner.n_clusters
    return learner


def bench_save(args):
    from uhlm_ros.learners import load as load_learner
    print('one model save (mlp_art_rl, atomic: temp file + fsync + rename), %d saves each'
          % args.saves)
    print('  %-10s %12s %12s %12s %22s' % ('clusters', 'median ms', 'max ms', 'load ms',
                                           'median / save_period'))
    with tempfile.TemporaryDirectory() as folder:
        for n in (100, 1000):
            learner = learner_with(n)
            path = os.path.join(folder, 'model_%d.npz' % n)
            times = []
            for _ in range(args.saves):
                t = time.perf_counter()
                learner.save(path)
                times.append(time.perf_counter() - t)
            t = time.perf_counter()
            again = load_learner(path)
            load = time.perf_counter() - t
            assert again.n_clusters == n
            med = statistics.median(times)
            print('  %-10d %12.2f %12.2f %12.2f %22.5f' % (n, med * 1e3, max(times) * 1e3,
                                                           load * 1e3, med / SAVE_PERIOD))


def _feeder(rclpy, ctx):
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan

    from uhlm_ros.nodes.common import CMD_VEL, LATCHED_1, RELIABLE_10

    class Feeder(Node):
        def __init__(self):
            super().__init__('bench_feeder', context=ctx)
            self.scan_pub = self.create_publisher(LaserScan, '/scan', 10)
            self.odom_pub = self.create_publisher(Odometry, '/odom', RELIABLE_10)
            self.goal_pub = self.create_publisher(PoseStamped, '/current_goal', LATCHED_1)
            self.cmds = []
            self.create_subscription(Twist, '/cmd_vel',
                                     lambda m: self.cmds.append((time.monotonic(), m)), CMD_VEL)

        def observe(self, k, n=12):
            scan, odom = LaserScan(), Odometry()
            for msg in (scan, odom):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 500_000_000,
                                                                        1_000_000_000)
            scan.angle_min, scan.angle_increment = -math.pi, 2 * math.pi / n
            scan.range_min, scan.range_max, scan.scan_time = 0.05, 6.0, 0.5
            scan.ranges = [2.0] * n
            odom.pose.pose.position.x = odom.pose.pose.position.y = 5.0
            odom.pose.pose.orientation.w = 1.0
            self.scan_pub.publish(scan)
            self.odom_pub.publish(odom)
            return time.monotonic()

    return Feeder()


def bench_stale(args):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from uhlm_ros.nodes.controller_node import ControllerNode
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    executor = SingleThreadedExecutor(context=ctx)
    ctrl = ControllerNode(context=ctx)          # defaults: input_timeout as shipped
    feeder = _feeder(rclpy, ctx)
    executor.add_node(ctrl)
    executor.add_node(feeder)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            executor.spin_once(timeout_sec=0.001)
        return cond()

    msg = feeder.goal_pub.msg_type()
    msg.pose.position.x, msg.pose.position.y = 6.0, 5.0
    feeder.goal_pub.publish(msg)
    assert spin_until(lambda: ctrl.goal is not None, 10.0), 'controller saw no goal'
    latencies, k = [], 0
    for _ in range(args.trials):
        for _ in range(5):                     # a lockstep burst: each step after its command
            k += 1
            n = len(feeder.cmds)
            last = feeder.observe(k)
            assert spin_until(lambda: len(feeder.cmds) > n, 5.0), 'no command'
        n = len(feeder.cmds)
        assert spin_until(lambda: len(feeder.cmds) > n, 10.0), 'no stop'
        t, cmd = feeder.cmds[-1]
        assert cmd.linear.x == 0.0 and cmd.angular.z == 0.0
        latencies.append(t - last)
        k += 3                                 # the next burst is a new episode
    executor.shutdown()
    for node in (ctrl, feeder):
        node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    med, worst = statistics.median(latencies), max(latencies)
    print('stale-input stop (default input_timeout %.2f s): last observation -> zero Twist, '
          '%d trials' % (ctrl.values['input_timeout'], len(latencies)))
    print('  %-8s %10s %10s %12s' % ('', 'seconds', 'target', 'ratio'))
    print('  %-8s %10.3f %10.3f %12.2f' % ('median', med, STALE_TARGET, med / STALE_TARGET))
    print('  %-8s %10.3f %10.3f %12.2f' % ('max', worst, STALE_TARGET, worst / STALE_TARGET))


def _rss_mb(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return math.nan


def bench_soak(args):
    """critic_node as `ros2 run` starts it; this process publishes oversized scans + odom."""
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from uhlm_ros.nodes.common import RELIABLE_200, SENSOR_DEEP
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    exe = os.path.join(sys.prefix, 'lib', 'uhlm_ros', 'critic_node')
    proc = subprocess.Popen([exe], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    node = rclpy.create_node('bench_soak', context=ctx)
    scan_pub = node.create_publisher(LaserScan, '/scan', SENSOR_DEEP)
    odom_pub = node.create_publisher(Odometry, '/odom', RELIABLE_200)
    try:
        end = time.monotonic() + 30
        while (scan_pub.get_subscription_count() < 1 or odom_pub.get_subscription_count() < 1):
            assert time.monotonic() < end, 'critic_node did not subscribe'
            time.sleep(0.05)
        scan = LaserScan()
        scan.range_min, scan.range_max, scan.scan_time = 0.05, 6.0, 0.5
        odom = Odometry()
        odom.pose.pose.orientation.w = 1.0
        if args.oversized == 'scan':
            scan.angle_min, scan.angle_increment = -math.pi, 2 * math.pi / SOAK_RANGES
            scan.ranges = array.array('f', [2.0]) * SOAK_RANGES
        else:       # odometry with a frame id as large as an oversized scan; no scans at all
            odom.header.frame_id = 'x' * (4 * SOAK_RANGES)
        pubs = (scan_pub, odom_pub) if args.oversized == 'scan' else (odom_pub,)
        warm = min(1000, args.soak // 10)
        time.sleep(1.0)
        marks = {'before any scan': _rss_mb(proc.pid)}      # subscribed, idle
        t0 = time.monotonic()
        for k in range(args.soak):
            for msg in (scan, odom):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                    (k + 1) * 500_000_000, 1_000_000_000)
            for pub in pubs:
                pub.publish(odom if pub is odom_pub else scan)
            if k + 1 == warm:
                time.sleep(1.0)
                marks['after warm-up'] = _rss_mb(proc.pid)
            if (k + 1) % max(args.soak // 10, 1) == 0:
                marks['%d' % (k + 1)] = _rss_mb(proc.pid)
        elapsed = time.monotonic() - t0
        time.sleep(2.0)
        after = _rss_mb(proc.pid)
        alive = proc.poll() is None
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_process(proc)
    before = marks['after warm-up']
    print('critic_node RSS over %d %s, %.0f msg/s sent'
          % (args.soak, 'scans of %d ranges (+ odometry)' % SOAK_RANGES
             if args.oversized == 'scan' else 'odometry messages with a %d-byte frame id'
             % (4 * SOAK_RANGES), args.soak / elapsed))
    print('  ' + '  '.join('%s: %.1f MB' % kv for kv in marks.items()))
    print('  %-22s %10s %10s %12s %12s' % ('', 'RSS MB', 'growth MB', 'bound MB', 'ratio'))
    print('  %-22s %10.1f' % ('before any scan', marks['before any scan']))
    print('  %-22s %10.1f' % ('after %d (warm-up)' % warm, before))
    print('  %-22s %10.1f %10.1f %12.1f %12.2f' % ('after the soak', after, after - before,
                                                   RSS_GROWTH_TARGET,
                                                   (after - before) / RSS_GROWTH_TARGET))
    print('  critic alive at the end: %s; exit code after SIGTERM: %s' % (alive, proc.returncode))


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--only', default='save,stale,soak')
    p.add_argument('--saves', type=int, default=20)
    p.add_argument('--trials', type=int, default=10)
    p.add_argument('--soak', type=int, default=100_000, help='oversized scans to send')
    p.add_argument('--oversized', choices=('scan', 'odom'), default='scan',
                   help='soak: oversized scans, or odometry with an oversized frame id')
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 184)))
    args = p.parse_args()
    parts = args.only.split(',')
    os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    from sim_node.dds_env import udp_localhost
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    udp_localhost(os.environ)
    if 'save' in parts:
        bench_save(args)
    if 'stale' in parts:
        bench_stale(args)
    if 'soak' in parts:
        bench_soak(args)


if __name__ == '__main__':
    main()
