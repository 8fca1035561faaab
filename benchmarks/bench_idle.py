"""Idle CPU of the nodes: a paused sim, a waiting controller and critic (no observations come),
each as `ros2 run` starts it, with each executor (``--executor single|events``, one graph each
on its own domain), measured from /proc over the same window; prints % of one core per node
against the 2% target (event-driven nodes, no polling timers; the EventsExecutor's bounded
spin_once wakes 10 times a second).

    .venv/bin/python benchmarks/bench_idle.py [--seconds 10] [--domain-id 140]
"""
import argparse
import os
import signal
import subprocess
import sys
import time

from uhlm_ros.graph.supervision import process_cpu_seconds

TARGET = 2.0     # % of one core


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--seconds', type=float, default=10.0, help='measuring window (wall s)')
    p.add_argument('--settle', type=float, default=4.0, help='wall s after start-up first')
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 140)))
    args = p.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    lib = os.path.join(sys.prefix, 'lib', 'uhlm_ros')
    cmds, envs = {}, {}
    for i, kind in enumerate(('single', 'events')):
        for name, args_ in (('sim_node (paused)', ['sim_node', '-p', 'paused:=true']),
                            ('controller_node (waiting)', ['controller_node', '-p',
                                                           'use_sim_time:=true']),
                            ('critic_node (waiting)', ['critic_node', '-p',
                                                       'use_sim_time:=true'])):
            label = '%s, %s' % (name, kind)
            cmds[label] = [os.path.join(lib, args_[0]), '--executor', kind, '--ros-args'] + \
                args_[1:]
            envs[label] = dict(env, ROS_DOMAIN_ID=str(args.domain_id + i))
    procs = {name: subprocess.Popen(cmd, env=envs[name], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True)
             for name, cmd in cmds.items()}
    try:
        time.sleep(args.settle)
        before = {name: process_cpu_seconds(proc.pid) for name, proc in procs.items()}
        t0 = time.monotonic()
        time.sleep(args.seconds)
        wall = time.monotonic() - t0
        after = {name: process_cpu_seconds(proc.pid) for name, proc in procs.items()}
    finally:
        for proc in procs.values():
            proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            proc.wait(timeout=20)
    print('idle CPU over %.1f s (%% of one core; target <= %.0f%%)' % (wall, TARGET))
    for name in cmds:
        pct = 100.0 * (after[name] - before[name]) / wall
        print('  %-34s %6.2f %%  %s' % (name, pct, 'ok' if pct <= TARGET else 'OVER'))


if __name__ == '__main__':
    main()
