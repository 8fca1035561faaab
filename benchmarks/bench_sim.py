"""Throughput of the headless simulator core: World.step + World.scan per second.

    .venv/bin/python benchmarks/bench_sim.py [--world one_obstacle] [--steps 20000] [--ros 3]

Drives the robot with a seeded mix of the paper's actions (keep direction, +-30 degree turns,
180 degree turn) plus random arcs, resetting at episode ends, and prints steps/s for each command
mix and for scan alone. With --ros SECONDS it also measures the lockstep round trip through
DDS: an in-process SimNode and a node answering every /scan with a /cmd_vel (use a free
ROS_DOMAIN_ID).
"""
import argparse
import math
import time

import numpy as np

from sim_node.world import load_world, World


def run(world, commands):
    world.reset()
    t0 = time.perf_counter()
    for v, w in commands:
        res = world.step(v, w)
        world.scan()
        if res.done:
            world.reset()
    return len(commands) / (time.perf_counter() - t0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--world', default='one_obstacle')
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--substeps', type=int, default=10)
    parser.add_argument('--beams', type=int, default=12)
    parser.add_argument('--ros', type=float, default=0.0, metavar='SECONDS',
                        help='also time lockstep stepping through ROS for this long')
    args = parser.parse_args(argv)
    spec = load_world(args.world)
    rng = np.random.default_rng(0)
    n = args.steps
    turn = math.radians(30) / 0.5
    actions = np.array([(0.5, 0.0), (0.5, turn), (0.5, -turn), (0.0, 2 * math.pi)])
    mixes = {
        'paper actions': actions[rng.integers(0, 4, n)],
        'random arcs': np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-6.3, 6.3, n)]),
        'straight, max speed': np.tile([1.0, 0.0], (n, 1)),
    }
    print('world %s, %d beams, substeps %d, %d steps per mix (step + scan):'
          % (spec.name, args.beams, args.substeps, n))
    for label, commands in mixes.items():
        world = World(spec, seed=0, n_beams=args.beams, substeps=args.substeps)
        rate = run(world, [(float(v), float(w)) for v, w in commands])
        print('  %-20s %9.0f steps/s' % (label, rate))
    world = World(spec, seed=0, n_beams=args.beams)
    world.reset()
    t0 = time.perf_counter()
    for _ in range(n):
        world.scan()
    print('  %-20s %9.0f scans/s' % ('scan only', n / (time.perf_counter() - t0)))
    if args.ros > 0:
        print('  %-20s %9.0f steps/s' % ('ROS lockstep', ros_lockstep_rate(args.world, args.ros)))


def ros_lockstep_rate(world, seconds):
    """Observations per wall second of a SimNode answered by an echo node, one executor."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import LaserScan

    from sim_node.node import SimNode

    rclpy.init()
    try:
        sim = SimNode(parameter_overrides=[Parameter('world', value=world),
                                           Parameter('episode_timeout', value=1e6)])
        echo = Node('bench_echo')
        pub = echo.create_publisher(Twist, '/cmd_vel', 1)
        count = [0]

        def answer(_msg):
            count[0] += 1
            cmd = Twist()
            cmd.linear.x, cmd.angular.z = 0.5, 0.3
            pub.publish(cmd)

        echo.create_subscription(LaserScan, '/scan', answer, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(sim)
        executor.add_node(echo)
        while count[0] < 5:
            executor.spin_once(timeout_sec=0.1)
        start, t0 = count[0], time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            executor.spin_once(timeout_sec=0.1)
        rate = (count[0] - start) / (time.perf_counter() - t0)
        executor.shutdown()
        sim.destroy_node()
        echo.destroy_node()
        return rate
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
