"""benchmarks/bench_sim.py --robots: its generated worlds load for every robot count it is run
with, and its table counts the robot-steps every running robot took."""
import importlib.util
import math
import os

from sim_node.world import parse_world, World

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_benchmark(name):
    """benchmarks/<name>.py imported as a module (benchmarks/ is not a package)."""
    spec = importlib.util.spec_from_file_location(
        name, os.path.join(ROOT, 'benchmarks', name + '.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _bench():
    return load_benchmark('bench_sim')


def test_fleet_worlds_hold_n_robots_at_one_density():
    bench = _bench()
    for n in (1, 4, 16, 64):
        spec = bench.fleet_spec(n)              # parse_world: starts apart, goals free
        k = math.ceil(math.sqrt(n))
        assert len(spec.robots) == n and len(spec.obstacles) == n
        assert spec.size == (bench.CELL * k, bench.CELL * k)
        for robot in spec.robots:
            assert math.dist(robot.start[:2], robot.goal) >= bench.CELL / 2.0


def test_fleet_run_counts_the_steps_of_running_robots_only():
    bench = _bench()
    world = World(bench.fleet_spec(4), seed=0, episode_timeout=5.0)    # 10 steps an episode
    commands = [[(0.5, 0.0)] * 4 for _ in range(25)]
    steps, robot_steps, seconds = bench.run_fleet(world, commands)
    assert steps == 25 and seconds > 0.0
    # every goal is at least CELL / 2 = 3 m from its start, out of reach in 10 steps of
    # 0.25 m: every robot runs every step, through 2.5 episodes
    assert robot_steps == 100
    # a robot that reaches its goal stops counting: 'near' starts 1 m from its goal (radius
    # 0.3) and drives straight at it, 0.25 m a step, so it takes 3 steps of each 10-step episode
    near = parse_world({'name': 'near', 'size': [12.0, 6.0], 'robots': [
        {'name': 'far', 'radius': 0.2, 'start': [1.0, 1.0, 0.0],
         'goal': {'position': [11.0, 1.0], 'radius': 0.3}},
        {'name': 'near', 'radius': 0.2, 'start': [1.0, 4.0, 0.0],
         'goal': {'position': [2.0, 4.0], 'radius': 0.3}}]})
    world = World(near, seed=0, episode_timeout=5.0)
    steps, robot_steps, _ = bench.run_fleet(world, [[(0.5, 0.0)] * 2 for _ in range(20)])
    assert (steps, robot_steps) == (20, 2 * (10 + 3))
