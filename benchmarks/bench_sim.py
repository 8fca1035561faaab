"""Throughput of the headless simulator core: World.step + World.scan per second.

    .venv/bin/python benchmarks/bench_sim.py [--world one_obstacle] [--steps 20000] [--ros 3]
    .venv/bin/python benchmarks/bench_sim.py --robots 1,4,16,64 [--robot-steps 20000]
    .venv/bin/python benchmarks/bench_sim.py --headless [--world maze] [--episodes 10]

Drives the robot with a seeded mix of the paper's actions (keep direction, +-30 degree turns,
180 degree turn) plus random arcs, resetting at episode ends, and prints steps/s for each command
mix and for scan alone. With --ros SECONDS it also measures the lockstep round trip through
DDS: an in-process SimNode and a node answering every /scan with a /cmd_vel (use a free
ROS_DOMAIN_ID).

With --robots N1,N2,... it measures instead how the sim scales with the number of robots in
one world (fleet_spec): for each N, one World of N robots stepped by World.step_all with a
seeded paper-action mix per robot and one scan per running robot per step; it prints steps/s,
robot-steps/s and robot-steps/s relative to the first N (CPU time), in one run.

With --headless it measures instead the whole headless loop of the default configuration (the
controller's defaults: its learner on the map rule base with the map memory, the default
critic; ``run_headless``) beside the bare sim driven by the paper-action mix, both on CPU time,
interleaved ``--repeats`` times (the best of each kept), and prints their ratio (target: the
loop at 0.4 or more of the sim).
"""
import argparse
import math
import time

import numpy as np

from sim_node.world import load_world, parse_world, World

# fleet_spec: each robot gets a CELL x CELL m square of a k x k grid (k = ceil(sqrt(N))), so
# the density of robots and obstacles is the same for every N.
CELL = 6.0
# The paper's actions as (linear, angular) commands: keep direction, +-30 degrees, 180 degrees.
_TURN = math.radians(30) / 0.5
PAPER_ACTIONS = np.array([(0.5, 0.0), (0.5, _TURN), (0.5, -_TURN), (0.0, 2 * math.pi)])


def run(world, commands):
    world.reset()
    t0 = time.perf_counter()
    for v, w in commands:
        res = world.step(v, w)
        world.scan()
        if res.done:
            world.reset()
    return len(commands) / (time.perf_counter() - t0)


def fleet_spec(n):
    """A world of n robots in one arena: a k x k grid of CELL m cells (k = ceil(sqrt(n))), one
    robot per cell (the first n cells, row by row) at the cell's left third facing +x, and one
    disc obstacle at its right third; each robot's goal is the mirror of its start through the
    arena's centre (so the ways cross), or the cell's far end when that is its own cell."""
    k = max(1, math.ceil(math.sqrt(n)))
    side = CELL * k
    robots, obstacles = [], []
    for i in range(n):
        row, col = divmod(i, k)
        x0, y0 = col * CELL, row * CELL
        start = (x0 + CELL / 3.0, y0 + CELL / 2.0)
        goal = (side - start[0], side - start[1])
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) < CELL / 2.0:
            goal = (x0 + CELL - 0.5, y0 + CELL / 2.0)
        robots.append({'name': 'robot%d' % (i + 1), 'radius': 0.2,
                       'start': [start[0], start[1], 0.0], 'start_jitter': [0.2, 0.2, 0.3],
                       'goal': {'position': list(goal), 'radius': 0.3}})
        obstacles.append({'type': 'circle', 'center': [x0 + 2.0 * CELL / 3.0, y0 + CELL / 3.0],
                          'radius': 0.4})
    return parse_world({'name': 'fleet%d' % n, 'size': [side, side], 'robots': robots,
                        'obstacles': obstacles})


def run_fleet(world, commands):
    """(world steps, robot-steps, CPU seconds) of stepping ``world`` with ``commands`` (steps
    x robots x 2), one scan per running robot per step, resetting when the episode ends. CPU
    time of this process: the machine is shared, and the figures are compared in one run."""
    world.reset()
    robots = world.robots
    robot_steps = 0
    t0 = time.process_time()
    for row in commands:
        results = world.step_all(row)
        for robot, result in zip(robots, results):
            if result is not None:
                robot.scan()
                robot_steps += 1
        if world.done:
            world.reset()
    return len(commands), robot_steps, time.process_time() - t0


def fleet_scaling(counts, robot_steps, beams, substeps, repeats=3):
    """Print the scaling table: for each robot count, about ``robot_steps`` robot-steps, the
    best of ``repeats`` runs."""
    actions = [tuple(a) for a in PAPER_ACTIONS.tolist()]
    print('robots in one world (fleet_spec: %g m cells, one obstacle each), %d beams, '
          'substeps %d, paper actions, step_all + one scan per robot, ~%d robot-steps each, '
          'best of %d (CPU time):' % (CELL, beams, substeps, robot_steps, repeats))
    print('  %6s %10s %14s %10s' % ('robots', 'steps/s', 'robot-steps/s', 'relative'))
    base = None
    for n in counts:
        rng = np.random.default_rng(n)
        steps = max(20, robot_steps // n)
        picks = rng.integers(0, len(actions), size=(steps, n))
        commands = [[actions[a] for a in row] for row in picks]
        # best of `repeats` (the first run also warms up)
        best = None
        for _ in range(repeats):
            world = World(fleet_spec(n), seed=0, n_beams=beams, substeps=substeps)
            done, rsteps, seconds = run_fleet(world, commands)
            best = (done, rsteps, seconds) if best is None or seconds < best[2] else best
        done, rsteps, seconds = best
        rate = rsteps / seconds
        base = rate if base is None else base
        print('  %6d %10.0f %14.0f %10.2f' % (n, done / seconds, rate, rate / base))


def headless_against_sim(world, episodes, repeats, seed=0):
    """Print the default configuration's headless steps/s beside the bare sim's paper-action
    steps/s (CPU time, best of ``repeats``, interleaved) and their ratio."""
    from uhlm_ros.experiments.headless import run_headless, RunConfig
    spec = load_world(world)
    rng = np.random.default_rng(seed)
    commands = [(float(v), float(w)) for v, w in PAPER_ACTIONS[rng.integers(0, 4, 20000)]]
    best_loop = best_sim = 0.0
    for _ in range(repeats):
        t0 = time.process_time()
        rec, _ = run_headless(RunConfig(world=world, episodes=episodes, seed=seed))
        steps = sum(e.steps for e in rec.episodes)
        best_loop = max(best_loop, steps / (time.process_time() - t0))
        sim = World(spec, seed=seed)
        sim.reset()
        t0 = time.process_time()
        for v, w in commands:
            if sim.step(v, w).done:
                sim.reset()
            sim.scan()
        best_sim = max(best_sim, len(commands) / (time.process_time() - t0))
    print('world %s, CPU time, best of %d: the default configuration headless (%d episodes) '
          '%.0f steps/s, the bare sim (paper actions, step + scan) %.0f steps/s: ratio %.2f '
          '(target >= 0.40)' % (spec.name, repeats, episodes, best_loop, best_sim,
                                best_loop / best_sim))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--world', default='one_obstacle')
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--substeps', type=int, default=10)
    parser.add_argument('--beams', type=int, default=12)
    parser.add_argument('--ros', type=float, default=0.0, metavar='SECONDS',
                        help='also time lockstep stepping through ROS for this long')
    parser.add_argument('--robots', default='', metavar='N1,N2,...',
                        help='instead: robots-in-one-world scaling for these robot counts')
    parser.add_argument('--robot-steps', type=int, default=20000,
                        help='with --robots: robot-steps per robot count')
    parser.add_argument('--repeats', type=int, default=3,
                        help='with --robots or --headless: runs (the best is kept)')
    parser.add_argument('--headless', action='store_true',
                        help='instead: the default configuration headless against the bare sim')
    parser.add_argument('--episodes', type=int, default=10, help='with --headless: episodes')
    args = parser.parse_args(argv)
    if args.headless:
        headless_against_sim(args.world, args.episodes, max(1, args.repeats))
        return
    if args.robots:
        counts = [int(v) for v in args.robots.split(',')]
        if not counts or min(counts) < 1:
            parser.error('--robots needs robot counts >= 1, e.g. 1,4,16,64')
        fleet_scaling(counts, args.robot_steps, args.beams, args.substeps, max(1, args.repeats))
        return
    spec = load_world(args.world)
    rng = np.random.default_rng(0)
    n = args.steps
    mixes = {
        'paper actions': PAPER_ACTIONS[rng.integers(0, 4, n)],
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
