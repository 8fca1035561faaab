"""The map memory (obstacle points of earlier episodes start each episode's map): the agent's
own, beside the episode map, with the map's prior, the hand-over between episodes, its file
with the run's state, and the true goal for place situations on the map rule base."""
from dataclasses import replace
import json
import math
import os

import numpy as np
import pytest
from test_navigation_boundary import box, drive, scene

from uhlm_ros import learners
from uhlm_ros.experiments.cells import REPEAT_SEED_OFFSET
from uhlm_ros.experiments.headless import FrozenLearner, run_headless, RunConfig
from uhlm_ros.experiments.registry import CONDITIONS, MAZE_CRITIC
from uhlm_ros.learners.base import Learner
from uhlm_ros.navigation.agent import Agent, AgentConfig
from uhlm_ros.navigation.episode_map import EpisodeMap, MapConfig
from uhlm_ros.navigation.map_memory import MapMemory, memory_arrays, read_memory
from uhlm_ros.params import agent_config, check_values, controller_params

GOAL = (6.0, 0.0)
WORLDS = os.path.join(os.path.dirname(__file__), 'worlds')


def test_prior_points_are_marked_and_not_handed_back_as_the_episodes_own():
    m = EpisodeMap(MapConfig())
    assert m.set_prior([(3.0, 0.0), (3.0, 0.25), (math.nan, 1.0)]) == 2   # NaN row dropped
    d = np.full(12, 10.0)                       # nothing in range: the scan marks nothing
    m.sense(d, 10.0, (0.0, 0.0, 0.0), GOAL)
    assert m.lethal[m.cell_of(3.0, 0.0)] and m.lethal[m.cell_of(3.0, 0.25)]
    assert m.episode_marks().shape == (0, 2)
    # a wall the scan shows is the episode's own
    d[6] = 1.0
    m.sense(d, 10.0, (0.5, 0.0, 0.0), GOAL)
    own = m.episode_marks()
    assert own.shape == (1, 2) and own[0, 0] == pytest.approx(1.5 + 0.25 * 0.25)
    m.reset()
    assert m.episode_marks().shape == (0, 2) and m._n_prior == 0


def test_prior_is_refused_once_the_episode_has_started_or_misshapen():
    m = EpisodeMap(MapConfig())
    with pytest.raises(ValueError):
        m.set_prior(np.zeros((3, 3)))
    assert m.set_prior([]) == 0
    m.sense(np.full(12, 10.0), 10.0, (0.0, 0.0, 0.0), GOAL)
    with pytest.raises(ValueError, match='started'):
        m.set_prior([(1.0, 1.0)])


def test_a_prior_wall_changes_the_first_plan():
    """A wall across the straight line, known from the start, sends the first plan round it."""
    wall = [(3.0, y) for y in np.arange(-3.0, 3.01, 0.1)]
    fresh, primed = EpisodeMap(MapConfig()), EpisodeMap(MapConfig())
    primed.set_prior(wall)
    d = np.full(12, 10.0)
    straight = fresh.sense(d, 10.0, (0.0, 0.0, 0.0), GOAL)
    around = primed.sense(d, 10.0, (0.0, 0.0, 0.0), GOAL)
    # fresh: about the straight line (0.11 rad: the grid's path to a cell centre), 6.1 m;
    # primed: 45 degrees off it, round the end of the wall, 10.5 m
    assert abs(math.atan2(straight[1], straight[0])) < 0.2
    assert abs(math.atan2(around[1], around[0])) > 0.6
    assert math.hypot(*around) > math.hypot(*straight) + 3.0


def test_memory_averages_noisy_points_into_one_centre_per_radius():
    memory = MapMemory(radius=0.1)
    rng = np.random.default_rng(1)
    true = np.array([[2.0, 1.0], [4.0, -1.0]])
    pts = np.repeat(true, 200, axis=0) + rng.normal(0.0, 0.01, size=(400, 2))
    assert memory.learn(pts) == 400
    centres = memory.points()
    assert centres.shape == (2, 2) and memory.n_points_ == 2
    np.testing.assert_allclose(np.sort(centres, axis=0), np.sort(true, axis=0), atol=0.005)
    # non-finite rows are dropped, a wrong shape is refused
    assert memory.learn(np.array([[math.nan, 0.0], [2.0, 1.0]])) == 1
    with pytest.raises(ValueError):
        memory.learn(np.zeros((2, 3)))
    assert MapMemory().points() is None and MapMemory().learn([]) == 0


def test_memory_parameters_are_checked_and_are_the_controllers():
    for bad in (dict(radius=0.0), dict(radius=math.nan), dict(max_points=0),
                dict(max_points=1.5)):
        with pytest.raises(ValueError):
            MapMemory(**bad)
    with pytest.raises(ValueError, match='memory_radius'):
        MapConfig(memory_radius=-1.0)
    # the map's parameters, for every learner, with the defaults and ranges they had
    for learner in ('uhlm', 'rnn_rl', 'rules', 'qlearning'):
        table = {p.name: p for p in controller_params(learner)}
        assert (table['map.memory'].default, table['map.memory_radius'].default,
                table['map.memory_max'].default) == (True, 0.1, 20000)
        assert table['map.memory_forget'].default == 3 and table['map.memory_forget'].read_only
        assert table['map.memory'].read_only
        values = check_values(controller_params(learner), {'map.memory': True})
        cfg = agent_config(values)
        assert cfg.map.memory and (cfg.map.memory_radius, cfg.map.memory_max) == (0.1, 20000)
        with pytest.raises(ValueError, match='memory_radius'):
            check_values(controller_params(learner), {'map.memory_radius': 0.0})
        # the earlier names are read for one release
        with pytest.warns(DeprecationWarning, match='map_memory is now map.memory'):
            assert agent_config(check_values(controller_params(learner),
                                             {'map_memory': True})).map.memory
    # no learner takes them any more
    for name in ('uhlm', 'rnn_rl'):
        with pytest.raises(ValueError, match='takes no parameter'):
            learners.make(name, map_memory=True)
        assert 'map_memory' not in learners.parameters(name)


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl', 'mlp_art_rl'])
def test_the_run_state_file_keeps_the_memory_beside_the_learner(tmp_path, name):
    lr = learners.make(name, seed=0)
    memory = MapMemory()
    memory.learn(np.array([[1.0, 2.0], [3.0, 4.0]]))
    path = tmp_path / 'm.npz'
    lr.save(path, memory_arrays(memory))
    back = learners.load(path, name)
    assert back.name == name
    again = MapMemory()
    assert read_memory(path, again) == 2
    np.testing.assert_array_equal(again.points(), memory.points())
    np.testing.assert_array_equal(again.art_.counts_, memory.art_.counts_)
    # the learner's own file knows nothing of the map: saved without it, no memory
    lr.save(tmp_path / 'plain.npz')
    empty = MapMemory()
    assert read_memory(tmp_path / 'plain.npz', empty) == 0 and empty.points() is None
    assert memory_arrays(MapMemory()) == {}
    with pytest.raises(ValueError, match='clash'):
        lr.save(tmp_path / 'x.npz', {'__learner__': np.array('other')})


def _old_file(path, name, centres):
    """A file as the learner wrote it while it held the memory: the memory among its learned
    state (learned.memory.*) and map_memory / memory_radius / memory_max among its
    parameters."""
    lr = learners.make(name, seed=0)
    lr.save(path)
    arrays = dict(np.load(path, allow_pickle=False))
    params = json.loads(str(arrays['__params__']))
    params.update(map_memory=True, memory_radius=0.1, memory_max=20000)
    arrays['__params__'] = np.array(json.dumps(params))
    arrays['learned.memory.centers'] = np.asarray(centres, dtype=float).reshape(-1, 2)
    arrays['learned.memory.counts'] = np.ones(len(arrays['learned.memory.centers']),
                                              dtype=np.int64)
    np.savez(path, **arrays)
    return lr


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_a_file_from_when_the_learner_held_the_memory_still_loads_it(tmp_path, name):
    path = tmp_path / 'old.npz'
    lr = _old_file(path, name, [[1.0, 2.0], [3.0, 4.0]])
    back = learners.load(path)
    assert back.name == name and back.get_params() == lr.get_params()
    memory = MapMemory()
    assert read_memory(path, memory) == 2
    np.testing.assert_array_equal(memory.points(), [[1.0, 2.0], [3.0, 4.0]])
    # one from before the memory existed at all: an empty memory
    empty = tmp_path / 'empty.npz'
    _old_file(empty, name, np.zeros((0, 2)))
    assert read_memory(empty, MapMemory()) == 0


def test_a_memory_that_is_not_finite_is_refused_naming_the_file(tmp_path):
    _old_file(tmp_path / 'bad.npz', 'uhlm', [[math.nan, 1.0]])
    with pytest.raises(ValueError, match='bad.npz.*not finite'):
        read_memory(tmp_path / 'bad.npz', MapMemory())
    lr = learners.make('uhlm', seed=0)
    lr.save(tmp_path / 'bad2.npz', {'map_memory.centers': np.array([[1.0, math.inf]]),
                                    'map_memory.counts': np.array([1])})
    with pytest.raises(ValueError, match='bad2.npz.*not finite'):
        read_memory(tmp_path / 'bad2.npz', MapMemory())
    lr.save(tmp_path / 'odd.npz', {'map_memory.centers': np.zeros((2, 2))})
    with pytest.raises(ValueError, match='odd.npz'):
        read_memory(tmp_path / 'odd.npz', MapMemory())


class _Recorder(Learner):
    """A model-zone learner that records the places the agent tells it."""

    name = 'recorder'

    def __init__(self):
        self.places = []

    def predict(self, x):
        return np.array([0.5, 0.4, 0.4, 0.1])

    def note_place(self, pose, goal):
        self.places.append(goal)


def _run(learner, rules, steps, memory=None, map_memory=True):
    """Drive ``learner`` in a 12 m arena with a wall across the way (test_navigation_boundary's
    driver, which starts with an end_episode); return (world, agent)."""
    spec = scene([box(5.0, 6.0, 0.4, 5.0)], (2.0, 6.0, 0.0), (9.0, 6.0))
    world, _, agent = drive(spec, learner, steps,
                            AgentConfig(rules=rules, map=MapConfig(memory=map_memory)), memory)
    return world, agent


def _memory(points):
    memory = MapMemory()
    memory.learn(points)
    return memory


def test_agent_hands_the_marks_over_and_primes_the_next_map():
    prior = np.array([[3.0, 2.0], [3.0, 2.25]])
    memory = _memory(prior)
    cfg = AgentConfig(rules='map', map=MapConfig(memory=True))
    assert Agent(_Recorder(), cfg, memory=memory).follower.goal_map._n_prior == 2   # at once
    _, agent = _run(_Recorder(), 'map', 5, memory)
    assert agent.memory is memory and memory.n_points_ == 2   # the first end_episode: no marks
    assert agent.follower.goal_map._n_prior == 2
    own = agent.follower.goal_map.episode_marks()
    assert len(own) > 0
    agent.end_episode()
    assert memory.n_points_ > 2                               # the episode's own marks
    assert agent.follower.goal_map._n_prior == memory.n_points_   # the next map starts from it
    assert agent.memory_points().shape == (memory.n_points_, 2)
    n = memory.n_points_
    # a frozen learner's run uses the memory but adds nothing to it
    _, agent = _run(FrozenLearner(_Recorder()), 'map', 5, memory)
    assert agent.follower.goal_map._n_prior == n
    agent.end_episode()
    assert memory.n_points_ == n
    # map_memory off: neither used nor added to; the boundary rule base has no map
    _, agent = _run(_Recorder(), 'map', 5, memory, map_memory=False)
    assert agent.follower.goal_map._n_prior == 0 and agent.memory_points() is None
    agent.end_episode()
    _, agent = _run(_Recorder(), 'boundary', 5, memory)
    agent.end_episode()
    assert memory.n_points_ == n and agent.follower.goal_map is None


def test_every_learner_on_the_map_rule_base_can_use_the_memory():
    """The switch is the controller's: a learner that learns nothing (rules) gets a memory too.
    A run hands the memory it ended with (``recorder.memory``) to the next run that is given it
    (``memory=``); frozen, that run adds nothing; a run given none starts with an empty one."""
    cfg = RunConfig(world='maze', episodes=2, seed=0, learner='rules',
                    controller={'rules': 'map', 'map.memory': True})
    rec, lr = run_headless(cfg)
    memory = rec.memory
    n = memory.n_points_
    assert n > 0
    plain, _ = run_headless(RunConfig(world='maze', episodes=2, seed=0, learner='rules',
                                      controller={'rules': 'map', 'map.memory': False}))
    assert rec.episodes[0].steps == plain.episodes[0].steps     # the first: nothing remembered
    assert rec.episodes[1].steps != plain.episodes[1].steps
    frozen, _ = run_headless(cfg, learner=lr, memory=memory, freeze=True)
    assert frozen.memory is memory and memory.n_points_ == n
    again, _ = run_headless(cfg, learner=lr, memory=memory)
    assert again.memory is memory and memory.n_points_ > n
    fresh, _ = run_headless(replace(cfg, episodes=1), learner=lr)
    assert fresh.memory is not memory
    assert fresh.episodes[0].steps == plain.episodes[0].steps


def test_place_situations_hear_the_true_goal_on_the_map():
    """note_place gets the observation's true goal, not the map's virtual goal (a point that
    moves with the plan)."""
    for rules in ('map', 'boundary'):
        lr = _Recorder()
        world, _ = _run(lr, rules, 60, map_memory=False)
        assert lr.places, rules                 # model-zone decisions were asked
        goal = tuple(float(v) for v in world.goal)
        assert all(g == pytest.approx(goal) for g in lr.places), (rules, lr.places[:3])


def test_memory_conditions_pin_the_map_rule_base():
    for name in ('uhlm_memory', 'uhlm_map', 'qlearning_map', 'td_falcon_map'):
        c = CONDITIONS[name]
        assert c.rules == 'map' and c.critic == MAZE_CRITIC, name
    mem, abl = CONDITIONS['uhlm_memory'].controller(), CONDITIONS['uhlm_map'].controller()
    assert mem['map.memory'] is True and abl['map.memory'] is False
    assert {k: v for k, v in mem.items() if k != 'map.memory'} == \
        {k: v for k, v in abl.items() if k != 'map.memory'}


def test_memory_shortens_later_episodes_on_a_tuning_maze_and_frozen_keeps_it():
    """test/worlds/rooms (tuning material): with the memory the later episodes are shorter than
    the map rule base's (which repeats its first episode's exploration every time), and the
    frozen learner from new starts reaches the goal. Measured (seed 0, 4 episodes): 172, 73,
    70, 73 steps with the memory against 172, 96, 95, 94 without."""
    world = os.path.join(WORLDS, 'rooms.yaml')
    runs = {}
    for name in ('rules_map', 'uhlm_memory'):
        cond = CONDITIONS[name]
        cfg = RunConfig(world=world, episodes=4, seed=0, learner=cond.learner,
                        controller=cond.controller(), critic=dict(cond.critic))
        rec, lr = run_headless(cfg)
        runs[name] = (rec, lr)
    steps = {n: [e.steps for e in r.episodes] for n, (r, _) in runs.items()}
    assert steps['uhlm_memory'][0] == steps['rules_map'][0]     # the first episode: no memory
    assert sum(steps['uhlm_memory'][1:]) < 0.85 * sum(steps['rules_map'][1:]), steps
    assert all(e.success for e in runs['uhlm_memory'][0].episodes)
    learned, lr = runs['uhlm_memory']
    n_memory = learned.memory.n_points_
    assert n_memory > 0
    cond = CONDITIONS['uhlm_memory']
    cfg = RunConfig(world=world, episodes=2, seed=0 + REPEAT_SEED_OFFSET,
                    learner=cond.learner, controller=cond.controller(),
                    critic=dict(cond.critic))
    rec, _ = run_headless(cfg, learner=lr, memory=learned.memory, freeze=True)
    assert rec.memory is learned.memory
    assert learned.memory.n_points_ == n_memory                 # frozen: nothing added
    assert all(e.success for e in rec.episodes)


def test_a_frozen_bug2_is_bug2():
    """Bug2 is a rule base: a frozen run takes the same episodes as its learning phase, and not
    the map rule base's."""
    cfg = RunConfig(world='u_trap', episodes=2, seed=0, learner='rules',
                    controller={'rules': 'bug2'})
    learning, _ = run_headless(cfg)
    frozen, _ = run_headless(cfg, freeze=True)
    rules, _ = run_headless(RunConfig(world='u_trap', episodes=2, seed=0, learner='rules'))

    def key(rec):
        return [(e.outcome, e.steps, round(e.path_length, 9)) for e in rec.episodes]
    assert key(frozen) == key(learning)
    assert key(frozen) != key(rules)


# ------------------------------------------------------------------ forgetting
def _primed_map(forget=3):
    """A map primed with a remembered wall at x = 4 (y from -1 to 1) across the way to GOAL."""
    m = EpisodeMap(MapConfig(memory_forget=forget))
    wall = np.array([(4.0, y) for y in np.arange(-1.0, 1.01, 0.1)])
    m.set_prior(wall)
    return m, wall


def _look(m, k, ahead=10.0):
    """Observation ``k`` from near the origin facing +x: beam 6 runs along y = 0, through the
    remembered wall (``ahead`` = 10: no return; 4 - x: a return at the wall)."""
    d = np.full(12, 10.0)
    x = 0.05 * k
    d[6] = ahead if ahead >= 10.0 else ahead - x
    return m.sense(d, 10.0, (x, 0.0, 0.0), GOAL)


def test_a_remembered_wall_the_beams_pass_through_is_forgotten_after_memory_forget():
    m, wall = _primed_map(forget=3)
    cell = m.cell_of(4.0, 0.0) if m.shape else None
    for k in range(3):
        _look(m, k)
        cell = m.cell_of(4.0, 0.0)
        if k < 2:                               # two observations through it: still there
            assert m.hard[cell] and m.forgotten_prior().size == 0
    assert not m.hard[cell]                     # the third: cleared, in this episode already
    gone = m.forgotten_prior()
    assert gone.size >= 1
    assert all(m.cell_of(*wall[i]) == cell for i in gone)   # only the points of that cell
    assert m.hard[m.cell_of(4.0, 1.0)]          # the part no beam crossed is kept
    # a rebuilt grid (when the plan needs a bigger one) does not bring them back
    m._build((0.1, 0.0, 0.0), GOAL)
    assert not m.hard[m.cell_of(4.0, 0.0)] and m.hard[m.cell_of(4.0, 1.0)]


def test_a_remembered_wall_the_beams_return_from_is_kept():
    m, _ = _primed_map(forget=3)
    for k in range(8):
        _look(m, k, ahead=4.0)                  # every beam 6 ends at the wall
    assert m.hard[m.cell_of(4.0, 0.0)] and m.forgotten_prior().size == 0
    # a return resets the count: 2 passes, a return, 2 passes keep the point
    m, _ = _primed_map(forget=3)
    for k, ahead in enumerate((10.0, 10.0, 4.0, 10.0, 10.0)):
        _look(m, k, ahead)
    assert m.forgotten_prior().size == 0 and m.hard[m.cell_of(4.0, 0.0)]


def test_memory_forget_0_never_forgets():
    m, _ = _primed_map(forget=0)
    for k in range(10):
        _look(m, k)
    assert m.hard[m.cell_of(4.0, 0.0)] and m.forgotten_prior().size == 0


def test_the_memory_drops_the_points_an_episode_forgot():
    memory = MapMemory()
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    memory.learn(pts)
    assert memory.forget([1, 3, 3, 7, -1]) == 2              # repeats and strays ignored
    assert memory.points() == pytest.approx(pts[[0, 2]])
    assert memory.forget([]) == 0 and memory.n_points_ == 2


def test_the_agent_forgets_a_remembered_wall_that_is_gone_and_keeps_the_real_one():
    """A memory holding a wall at x = 3.5 that is not in the world (a door that opened) and
    the world's real wall at x = 5: one episode forgets most of the first; the real wall,
    which the beams return from, stays remembered."""
    ghost = np.array([(3.5, y) for y in np.arange(4.0, 8.01, 0.2)])
    memory = _memory(ghost)
    before = memory.n_points_
    _, agent = _run(_Recorder(), 'map', 60, memory)
    agent.end_episode()
    pts = memory.points()
    left = int(np.sum(np.abs(pts[:, 0] - 3.5) < 0.05))
    assert left < before // 2, (left, before)
    assert np.sum(np.abs(pts[:, 0] - 4.8) < 0.3) > 0          # the real wall's face (x = 4.8)
    # a frozen run forgets nothing (nor adds anything) in the memory
    memory = _memory(ghost)
    _, agent = _run(FrozenLearner(_Recorder()), 'map', 60, memory)
    agent.end_episode()
    assert memory.n_points_ == before


def test_learn_gives_the_centres_and_counts_of_presenting_each_point_to_the_art2():
    """MapMemory.learn searches the winner among nearby centres only: its centres and counts
    are exactly those of ART2.present point by point, with points on a lattice (equal
    distances, the first centre wins), repeated points, forgotten centres in between, and a
    cap reached in the middle of an episode (then the nearest of all captures)."""
    rng = np.random.default_rng(5)
    for trial in range(12):
        radius = (0.1, 0.05, 0.3)[trial % 3]
        cap = (20000, 40, 300, 20000)[trial % 4]
        fast, plain = MapMemory(radius, cap), MapMemory(radius, cap)
        for episode in range(4):
            pts = rng.normal(0.0, 2.0, size=(int(rng.integers(1, 400)), 2))
            if trial % 2:
                pts = np.round(pts / (0.5 * radius)) * (0.5 * radius)
            pts = np.vstack((pts, pts[:30]))
            assert fast.learn(pts) == len(pts)
            for p in pts:
                plain.art_.present(p)
            if episode == 1:
                gone = rng.integers(0, fast.n_points_, size=5)
                assert fast.forget(gone) == plain.forget(gone)
        assert fast.n_points_ == plain.n_points_ <= cap
        assert np.array_equal(fast.art_.cluster_centers_, plain.art_.cluster_centers_), trial
        assert np.array_equal(fast.art_.counts_, plain.art_.counts_), trial
