"""Steps per second of the same run headless (in-process, no DDS) and through the ROS graph
(three node processes in lockstep) with each executor (``--executor events|single``), the raw
DDS ping-pong rate between two processes with each executor, and where a lockstep step's time
goes (per-hop latencies), all measured in one run; prints them side by side with the goal line:
lockstep steps/s >= 60% of (EventsExecutor ping-pong round trips/s x 2/3).

Why 2/3: a lockstep step is a chain of 3 hops (sim -> scan/odom -> controller -> cmd_vel ->
sim, with the critic's award -> controller on the critical path), a round trip is 2.

The hop table comes from one more graph run with a listener in this process on the graph's
topics (scan, award, cmd_vel, uhlm/steps): the wall time each arrives at the listener, per step
(its own delivery latency is in every column alike, so the differences are the hops).

    .venv/bin/python benchmarks/bench_graph.py [--world one_obstacle] [--episodes 5]
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from uhlm_ros.experiments.headless import run_headless, RunConfig


def pong(kind):
    """The far end of the ping-pong: answer every ping at once (event-driven, like the nodes),
    spun by the ``kind`` executor as the nodes spin theirs (sim_node.executors)."""
    import signal

    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.signals import SignalHandlerOptions

    from sim_node.executors import create_executor
    from sim_node.qos import RELIABLE_10
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_pong')
    ex = create_executor(kind)
    ex.add_node(node)
    pub = node.create_publisher(Twist, 'pong', RELIABLE_10)
    node.create_subscription(Twist, 'ping', pub.publish, RELIABLE_10)
    try:
        while not stop:
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def ping_pong_rate(env, kind, seconds=5.0):
    """Round trips per second between this process and a pong process (reliable QoS, as the
    loop uses), with one message in flight at a time, both ends on the ``kind`` executor."""
    import rclpy
    from geometry_msgs.msg import Twist

    from sim_node.executors import create_executor
    from sim_node.qos import RELIABLE_10
    proc = subprocess.Popen([sys.executable, __file__, '--pong', kind], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_ping', context=ctx)
    ex = create_executor(kind, ctx)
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
    """(steps, wall s of the episodes, start-to-stop s, {node: CPU ms per step over the whole
    run, start-up included}) of one uhlm-graph run."""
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
        with open(os.path.join(out, 'summary.json')) as f:
            cpu = json.load(f).get('cpu_seconds', {})
    return steps, wall, total, {n: 1e3 * v / max(steps, 1) for n, v in cpu.items()}


def hop_latencies(args, env, kind):
    """Per-hop latencies (medians over the steps, ms) of one lockstep graph run on ``kind``,
    from a listener in this process (see the module docstring). The critical path of step k:
    scan k -> critic -> award of step k-1 -> controller -> cmd_vel k -> sim -> scan k + 1."""
    import threading

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist, Vector3Stamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    from sim_node.executors import create_executor
    from sim_node.qos import RECORDS

    def key(stamp):
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    node = rclpy.create_node('bench_hops', context=ctx)
    ex = create_executor('events', ctx)
    ex.add_node(node)
    scans, awards, decisions, cmds = {}, {}, {}, []
    now = time.perf_counter
    node.create_subscription(LaserScan, 'scan', lambda m: scans.setdefault(
        key(m.header.stamp), now()), qos_profile_sensor_data)
    node.create_subscription(Vector3Stamped, 'award', lambda m: awards.setdefault(
        key(m.header.stamp), now()), RECORDS)
    node.create_subscription(DiagnosticArray, 'uhlm/steps', lambda m: decisions.setdefault(
        key(m.header.stamp), now()) if m.status[0].name.endswith('decision') else None,
        RECORDS)
    node.create_subscription(Twist, 'cmd_vel', lambda m: cmds.append(now()), 10)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.1)
    worker = threading.Thread(target=spin, daemon=True)
    worker.start()
    try:
        graph_rate(args, env, '--executor', kind)
    finally:
        stop.set()
        worker.join(2.0)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    keys = sorted(scans)
    cmd_times = sorted(cmds)
    hops = {'critic': [], 'controller': [], 'sim': [], 'record': []}
    for prev, k, nxt in zip(keys, keys[1:], keys[2:]):
        if k - prev != nxt - k or prev not in awards:
            continue            # an episode boundary or a missing award
        t_scan, t_award, t_next = scans[k], awards[prev], scans[nxt]
        later = [t for t in cmd_times if t_scan < t < t_next]
        if len(later) != 1:
            continue
        t_cmd = later[0]
        hops['critic'].append(t_award - t_scan)
        hops['controller'].append(t_cmd - t_award)
        hops['sim'].append(t_next - t_cmd)
        if k in decisions:
            hops['record'].append(decisions[k] - t_cmd)
    import statistics
    return {h: (1e3 * statistics.median(v) if v else math.nan, len(v)) for h, v in hops.items()}


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--episodes', type=int, default=5)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 140)))
    p.add_argument('--pong', metavar='KIND', help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.pong:
        return pong(args.pong)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    os.environ.update(env)
    t0 = time.perf_counter()
    rec, _ = run_headless(RunConfig(world=args.world, episodes=args.episodes, seed=args.seed))
    headless_s = time.perf_counter() - t0
    headless_steps = len(rec.steps)
    kinds = ('single', 'events')
    ping = {k: ping_pong_rate(env, k) for k in kinds}
    graph = {k: graph_rate(args, env, '--executor', k) for k in kinds}
    late = {k: graph_rate(args, env, '--executor', k, '--set',
                          'controller_node.award_timeout=0.0') for k in kinds}
    hops = {k: hop_latencies(args, env, k) for k in kinds}
    h_rate = headless_steps / headless_s
    g_rate = {k: graph[k][0] / graph[k][1] for k in kinds}
    l_rate = {k: late[k][0] / late[k][1] for k in kinds}
    floor = ping['events'] * 2.0 / 3.0
    print('%s, %d episodes, seed %d' % (args.world, args.episodes, args.seed))
    print('  headless         %6d steps in %6.2f s  %8.0f steps/s'
          % (headless_steps, headless_s, h_rate))
    print('  %-36s %12s %12s %7s' % ('', 'single', 'events', 'ratio'))
    row = '  %-36s %12.0f %12.0f %7.2f'
    print(row % ('DDS ping-pong (round trips/s)', ping['single'], ping['events'],
                 ping['events'] / ping['single']))
    print(row % ('lockstep graph (steps/s)', g_rate['single'], g_rate['events'],
                 g_rate['events'] / g_rate['single']))
    print('  %-36s %12.0f %12.0f %7.2f' % (
        'same, award_timeout 0 (steps/s)', l_rate['single'], l_rate['events'],
        l_rate['events'] / l_rate['single']))
    print('  (award_timeout 0: the award off the critical path, learned one step late; not the '
          'headless order)')
    for node in ('sim_node', 'controller_node', 'critic_node'):
        single, events = graph['single'][3].get(node), graph['events'][3].get(node)
        if single is not None and events is not None:
            print(row.replace('%12.0f %12.0f %7.2f', '%12.2f %12.2f %7.2f')
                  % ('%s CPU ms/step *' % node, single, events, events / single))
    print('  (* CPU of the whole run over its steps, start-up and imports included)')
    print('  per-hop latency, median ms (steps measured):')
    for hop, what in (('critic', 'scan k -> critic -> award k-1'),
                      ('controller', 'award k-1 -> controller -> cmd_vel k'),
                      ('sim', 'cmd_vel k -> sim step -> scan k+1'),
                      ('record', 'cmd_vel k -> decision record (off the path)')):
        single, events = hops['single'][hop], hops['events'][hop]
        print('    %-46s %7.2f (%d) %7.2f (%d)'
              % (what, single[0], single[1], events[0], events[1]))
    print('  ratio headless / graph (events): %.1f;  graph (events) / (events ping-pong x 2/3 ='
          ' %.0f): %.0f%% (goal >= 60%%); award_timeout 0: %.0f%%' % (
              h_rate / g_rate['events'], floor, 100.0 * g_rate['events'] / floor,
              100.0 * l_rate['events'] / floor))


if __name__ == '__main__':
    main()
