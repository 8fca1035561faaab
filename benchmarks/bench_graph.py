"""Steps per second of the same run headless (in-process, no DDS) and through the ROS graph
(three node processes in lockstep), and the raw DDS ping-pong rate between two processes, all
measured in the same run; prints them side by side with the issue-10 goal:
lockstep steps/s >= 60% of (ping-pong round trips/s x 2/3).

Why 2/3: a lockstep step is a chain of 3 hops (sim -> scan/odom -> controller -> cmd_vel ->
sim, with the critic's award -> controller on the critical path), a round trip is 2.

    .venv/bin/python benchmarks/bench_graph.py [--world one_obstacle] [--episodes 5]
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time

from uhlm_ros.experiments.headless import run_headless, RunConfig


def pong():
    """The far end of the ping-pong: answer every ping at once (event-driven, like the nodes)."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.executors import ExternalShutdownException

    from sim_node.qos import RELIABLE_10
    rclpy.init()
    node = rclpy.create_node('bench_pong')
    pub = node.create_publisher(Twist, 'pong', RELIABLE_10)
    node.create_subscription(Twist, 'ping', pub.publish, RELIABLE_10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def ping_pong_rate(env, seconds=5.0):
    """Round trips per second between this process and a pong process (reliable QoS, as the
    loop uses), with one message in flight at a time."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.executors import SingleThreadedExecutor

    from sim_node.qos import RELIABLE_10
    proc = subprocess.Popen([sys.executable, __file__, '--pong'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_ping', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    count = [0]
    pub = node.create_publisher(Twist, 'ping', RELIABLE_10)

    def on_pong(msg):
        count[0] += 1
        pub.publish(msg)

    sub = node.create_subscription(Twist, 'pong', on_pong, RELIABLE_10)
    try:
        deadline = time.monotonic() + 60
        while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) and \
                time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        ex.spin_once(timeout_sec=0.5)
        pub.publish(Twist())
        while count[0] < 20:                       # warm up
            ex.spin_once(timeout_sec=1.0)
        n0, t0 = count[0], time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            ex.spin_once(timeout_sec=1.0)
        return (count[0] - n0) / (time.perf_counter() - t0)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        proc.terminate()
        proc.wait(timeout=20)


def graph_rate(args, env, *extra):
    """(steps, wall s of the episodes, start-to-stop s) of one uhlm-graph run."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        exe = os.path.join(sys.prefix, 'bin', 'uhlm-graph')
        t0 = time.perf_counter()
        subprocess.run([exe, '--world', args.world, '--episodes', str(args.episodes),
                        '--seed', str(args.seed), '--out', out, '--domain-id',
                        str(args.domain_id), *extra], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, env=env)
        total = time.perf_counter() - t0
        with open(os.path.join(out, 'steps.csv')) as f:
            steps = sum(1 for _ in csv.DictReader(f))
        with open(os.path.join(out, 'episodes.csv')) as f:
            # wall time from each episode's start event to its end (start-up excluded)
            wall = sum(float(e['wall_time']) for e in csv.DictReader(f))
    return steps, wall, total


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--episodes', type=int, default=5)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 140)))
    p.add_argument('--pong', action='store_true', help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.pong:
        return pong()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    os.environ.update(env)
    t0 = time.perf_counter()
    rec, _ = run_headless(RunConfig(world=args.world, episodes=args.episodes, seed=args.seed))
    headless_s = time.perf_counter() - t0
    headless_steps = len(rec.steps)
    ping = ping_pong_rate(env)
    graph = graph_rate(args, env)
    late = graph_rate(args, env, '--set', 'controller_node.award_timeout=0.0')
    h_rate = headless_steps / headless_s
    g_rate = graph[0] / graph[1]
    l_rate = late[0] / late[1]
    floor = ping * 2.0 / 3.0
    print('%s, %d episodes, seed %d' % (args.world, args.episodes, args.seed))
    print('  headless         %6d steps in %6.2f s  %8.0f steps/s'
          % (headless_steps, headless_s, h_rate))
    print('  lockstep graph   %6d steps in %6.2f s  %8.0f steps/s  (start to stop %.1f s)'
          % (graph[0], graph[1], g_rate, graph[2]))
    print('  same, award_timeout 0 (award off the critical path, learns one step late; not '
          'the headless order)\n                   %6d steps in %6.2f s  %8.0f steps/s'
          % (late[0], late[1], l_rate))
    print('  DDS ping-pong                                %8.0f round trips/s  (x 2/3 = %.0f)'
          % (ping, floor))
    print('  ratio headless / graph: %.1f;  graph / (ping-pong x 2/3): %.0f%% (goal >= 60%%); '
          'award_timeout 0: %.0f%%' % (h_rate / g_rate, 100.0 * g_rate / floor,
                                       100.0 * l_rate / floor))


if __name__ == '__main__':
    main()
