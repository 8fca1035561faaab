"""Several robots in the headless runner, the sweep's cells and the trajectory plot (no rclpy):
run_fleet on the shipped crossing world, its per-robot records, seeds and determinism, the one-
robot case, a multi-robot cell, and the plot with every robot."""
import csv
import math

import numpy as np
import pytest
import yaml

from sim_node.plotting import plot_trajectories, robot_colours
from sim_node.world import load_world, World
from uhlm_ros.experiments import aggregate, cells
from uhlm_ros.experiments.headless import run_fleet, run_headless, RunConfig
from uhlm_ros.navigation.agent import Agent
from uhlm_ros.navigation.award import AwardConfig
from uhlm_ros.navigation.loop import ControlLoop
from uhlm_ros.params import agent_config, check_values, controller_params, make_learner
from uhlm_ros.records import TERMINAL
from uhlm_ros.runlog import plot_fleet

# Two robots in two identical corridors, one above the other (a wall between): each sees
# exactly what the other sees, shifted by 4.3 m, so only their seeds can make them differ.
TWIN = {'name': 'twin', 'size': [8.0, 8.3],
        'robots': [
            {'name': 'low', 'radius': 0.2, 'start': [1.0, 2.0, 0.0],
             'goal': {'position': [7.0, 2.0], 'radius': 0.3}},
            {'name': 'high', 'radius': 0.2, 'start': [1.0, 6.3, 0.0],
             'goal': {'position': [7.0, 6.3], 'radius': 0.3}}],
        'obstacles': [{'type': 'box', 'center': [4.0, 4.15], 'size': [8.0, 0.3]}]}


@pytest.fixture(scope='module')
def crossing():
    """Three episodes of the four crossing robots, default learner and rules, seed 0."""
    return run_fleet(RunConfig(world='crossing', episodes=3, seed=0))


def rows_of(recorder):
    return sorted(recorder.steps.values(), key=lambda r: r['time'])


def test_every_crossing_robot_reaches_its_goal_with_records_of_its_own(crossing):
    spec = load_world('crossing')
    assert [name for name, _, _ in crossing] == list(spec.robot_names)
    learners = [learner for _, _, learner in crossing]
    assert len({id(lr) for lr in learners}) == 4            # one learner per robot
    memories = [rec.memory for _, rec, _ in crossing]
    assert len({id(m) for m in memories}) == 4              # one map memory per robot
    for (name, rec, _), robot in zip(crossing, spec.robots):
        assert [e.episode for e in rec.episodes] == [0, 1, 2]
        assert any(e.outcome == 'goal' for e in rec.episodes), name
        for e in rec.episodes:
            rows = rec.episode_rows(e.episode)
            # steps + 1 observations, the last one terminal, each row its own step number
            assert len(rows) == e.steps + 1
            assert [r['step'] for r in rows] == list(range(e.steps + 1))
            assert [r['mode'] == TERMINAL for r in rows] == [False] * e.steps + [True]
            # the goal reached is this robot's own
            if e.outcome == 'goal':
                x, y = rows[-1]['x'], rows[-1]['y']
                assert math.hypot(x - robot.goal[0], y - robot.goal[1]) <= \
                    robot.goal_radius + 1e-6
            # the straight line runs from this robot's start to this robot's goal
            assert e.straight_line == pytest.approx(
                math.hypot(robot.goal[0] - rows[0]['x'], robot.goal[1] - rows[0]['y']))


def test_robots_observe_together_and_an_ended_robot_waits(crossing):
    """Every observation of a robot is at a stamp all the robots still running share; a robot
    that ended observes nothing more in that episode, and the episode lasts as long as its
    longest robot."""
    recorders = [rec for _, rec, _ in crossing]
    for episode in range(3):
        per_robot = [[r['time'] for r in rec.episode_rows(episode)] for rec in recorders]
        longest = max(per_robot, key=len)
        for times in per_robot:
            assert times == longest[:len(times)]          # the same stamps, then silence
        steps = [rec.episodes[episode].steps for rec in recorders]
        assert len(longest) == max(steps) + 1
    # the next episode starts after the last robot's terminal observation
    for episode in range(2):
        end = max(rec.episode_rows(episode)[-1]['time'] for rec in recorders)
        start = min(rec.episode_rows(episode + 1)[0]['time'] for rec in recorders)
        assert start > end


def test_the_same_seed_gives_the_same_records_per_robot():
    config = RunConfig(world='crossing', episodes=1, seed=4, learner='rules')
    a, b = run_fleet(config), run_fleet(config)
    for (na, ra, _), (nb, rb, _) in zip(a, b):
        assert na == nb
        assert rows_of(ra) == rows_of(rb)
        assert [(e.outcome, e.steps, e.path_length, e.collisions) for e in ra.episodes] == \
            [(e.outcome, e.steps, e.path_length, e.collisions) for e in rb.episodes]
    other = run_fleet(RunConfig(world='crossing', episodes=1, seed=5, learner='rules'))
    assert rows_of(other[0][1]) != rows_of(a[0][1])


def test_robots_are_seeded_apart(tmp_path):
    """Two robots in identical situations with the random learner in charge of every step:
    seeded seed and seed + 1, they choose differently (seeded alike they would not)."""
    path = tmp_path / 'twin.yaml'
    path.write_text(yaml.safe_dump(TWIN))
    fleet = run_fleet(RunConfig(world=str(path), episodes=1, seed=0, learner='random',
                                controller={'rules': 'none'}))
    low, high = ([r['action'] for r in rec.episode_rows(0)] for _, rec, _ in fleet)
    assert len(low) > 20 and len(high) > 20
    assert sum(a != b for a, b in zip(low, high)) > len(low) // 4
    # robot 0 is seeded as a one-robot run: alone in its corridor (the wall hides the other
    # robot), it chooses exactly as it does beside the other robot
    alone = tmp_path / 'alone.yaml'
    alone.write_text(yaml.safe_dump(dict(TWIN, robots=TWIN['robots'][:1])))
    ((_, rec, _),) = run_fleet(RunConfig(world=str(alone), episodes=1, seed=0,
                                         learner='random', controller={'rules': 'none'}))
    assert [r['action'] for r in rec.episode_rows(0)] == low


def test_one_robot_runs_as_it_always_did():
    config = RunConfig(world='one_obstacle', episodes=2, seed=3, learner='rules')
    rec, _ = run_headless(config)
    ((name, fleet_rec, _),) = run_fleet(config)
    assert name == ''
    assert rows_of(rec) == rows_of(fleet_rec)
    assert [e.steps for e in rec.episodes] == [e.steps for e in fleet_rec.episodes]
    with pytest.raises(ValueError, match='4 robots, expected 1: run it with run_fleet'):
        run_headless(RunConfig(world='crossing', episodes=1))
    with pytest.raises(ValueError, match='learners: one per robot'):
        run_fleet(RunConfig(world='crossing', episodes=1), learners=[None])


def test_a_loop_can_begin_without_reset_and_take_a_result_from_elsewhere():
    world = World('crossing', seed=0)
    values = check_values(controller_params('rules'), {'learner': 'rules', 'seed': 0})
    loops = [ControlLoop(robot, Agent(make_learner(values), agent_config(values), seed=0),
                         AwardConfig()) for robot in world.robots]
    world.reset()
    for loop in loops:
        loop.begin_episode(reset=False)         # a Robot has no reset(): it is not called
    assert world.episode == 0
    steps = [loop.run_step(act=False) for loop in loops]
    assert all(s.result is None for s in steps)                 # nothing stepped
    assert all(r.steps == 0 for r in world.robots)
    results = world.step_all([(s.decision.linear, s.decision.angular) for s in steps])
    for loop, result in zip(loops, results):
        assert loop.stepped(result) is result
    assert all(r.steps == 1 for r in world.robots)
    assert [loop.observe().step for loop in loops] == [1, 1, 1, 1]


def colour_present(image, colour, tol=0.06):
    rgb = np.asarray(colour[:3], dtype=float)
    return bool((np.abs(image[:, :, :3] - rgb).max(axis=2) < tol).sum() > 30)


def test_the_plot_draws_every_robot_in_its_colour(crossing, tmp_path):
    from matplotlib.image import imread
    spec = load_world('crossing')
    colours = robot_colours(spec)
    assert list(colours) == list(spec.robot_names) and len(set(colours.values())) == 4
    assert robot_colours('one_obstacle') == {}
    path = plot_fleet(crossing, spec, str(tmp_path / 'fleet.png'))
    image = imread(path)
    for name, colour in colours.items():
        assert colour_present(image, colour), name
    # one robot's trajectories alone, named
    only = [t for t in crossing[0][1].trajectories()]
    path = plot_trajectories(spec, only, str(tmp_path / 'one.png'),
                             robots=['robot1'] * len(only))
    assert colour_present(imread(path), colours['robot1'])
    with pytest.raises(ValueError, match="'robot9' not among the robots"):
        plot_trajectories(spec, only[:1], str(tmp_path / 'bad.png'), robots=['robot9'])
    with pytest.raises(ValueError, match='one name per trajectory'):
        plot_trajectories(spec, only, str(tmp_path / 'bad.png'), robots=[])


def test_a_sweep_cell_on_crossing_writes_rows_per_robot(tmp_path):
    config = cells.SweepConfig(conditions=('rules_map',), worlds=('crossing',), seeds=1,
                               episodes=2, repeat=1)
    record = cells.run_cell(config, 'rules_map', 'crossing', 0)
    names = list(load_world('crossing').robot_names)
    for phase, count in (('learn', 2), ('frozen', 1), ('unfrozen', 1)):
        data = record['phases'][phase]
        assert [e['robot'] for e in data['episodes']] == [n for n in names for _ in range(count)]
        assert [e['episode'] for e in data['episodes']] == list(range(count)) * 4
        assert data['trajectory_robots'] == [e['robot'] for e in data['episodes']]
        assert len(data['trajectories']) == len(data['episodes'])
    rows = aggregate.episode_rows([cells.jsonable(record)])
    assert aggregate.episode_columns(rows)[:4] == ('condition', 'world', 'seed', 'robot')
    eff = aggregate.sample_efficiency(rows, ['rules_map'], ['crossing'])
    assert sorted(eff[('rules_map', 'crossing')]['per_seed']) == [(0, n) for n in names]
    # a one-robot cell has no robot key, and its columns are those it always had
    single = cells.run_cell(cells.SweepConfig(conditions=('rules_map',),
                                              worlds=('one_obstacle',), seeds=1, episodes=1,
                                              repeat=0), 'rules_map', 'one_obstacle', 0)
    assert 'robot' not in single['phases']['learn']['episodes'][0]
    assert 'trajectory_robots' not in single['phases']['learn']
    one_rows = aggregate.episode_rows([cells.jsonable(single)])
    assert aggregate.episode_columns(one_rows) == aggregate.EPISODE_COLUMNS
    # both in one report: the robot column, '' for the one-robot world
    from uhlm_ros.experiments.report import write_report
    both = cells.SweepConfig(conditions=('rules_map',), worlds=('crossing', 'one_obstacle'),
                             seeds=1, episodes=2, repeat=1)
    single = cells.run_cell(both, 'rules_map', 'one_obstacle', 0)
    write_report(str(tmp_path), both, [cells.jsonable(record), cells.jsonable(single)])
    with open(tmp_path / 'episodes.csv') as f:
        table = list(csv.DictReader(f))
    assert {r['robot'] for r in table if r['world'] == 'crossing'} == set(names)
    assert {r['robot'] for r in table if r['world'] == 'one_obstacle'} == {''}
    assert (tmp_path / 'paths_rules_map_crossing_learn.png').stat().st_size > 0


def test_the_sweep_refuses_what_several_robots_cannot_run():
    with pytest.raises(ValueError, match='deep-RL condition'):
        cells.SweepConfig(conditions=('rules_map', 'sb3_ppo_agent'), worlds=('crossing',))
    with pytest.raises(ValueError, match='held-out world u_trap has 1 robot'):
        cells.SweepConfig(conditions=('rules_map',), worlds=('crossing',),
                          held_out=('u_trap',))
