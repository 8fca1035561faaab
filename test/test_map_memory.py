"""Issue 9f: uhlm's map memory (obstacle points of earlier episodes start each episode's map),
the episode map's prior, the agent's hand-over between episodes and the true goal for place
situations on the map rule base."""
import math
import os

import numpy as np
import pytest
from test_navigation_boundary import box, drive, scene

from uhlm_ros import learners
from uhlm_ros.experiments import sweep
from uhlm_ros.experiments.headless import FrozenLearner, run_headless, RunConfig
from uhlm_ros.learners.base import Learner
from uhlm_ros.navigation.agent import Agent, AgentConfig
from uhlm_ros.navigation.episode_map import EpisodeMap, MapConfig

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


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_memory_averages_noisy_points_into_one_centre_per_radius(name):
    lr = learners.make(name, seed=0, map_memory=True, memory_radius=0.1)
    rng = np.random.default_rng(1)
    true = np.array([[2.0, 1.0], [4.0, -1.0]])
    pts = np.repeat(true, 200, axis=0) + rng.normal(0.0, 0.01, size=(400, 2))
    assert lr.note_marks(pts) == 400
    centres = lr.prior_marks()
    assert centres.shape == (2, 2)
    np.testing.assert_allclose(np.sort(centres, axis=0), np.sort(true, axis=0), atol=0.005)
    # non-finite rows are dropped, a wrong shape is refused
    assert lr.note_marks(np.array([[math.nan, 0.0], [2.0, 1.0]])) == 1
    with pytest.raises(ValueError):
        lr.note_marks(np.zeros((2, 3)))


def test_without_map_memory_nothing_is_remembered():
    lr = learners.make('uhlm', seed=0)
    assert lr.note_marks(np.ones((5, 2))) == 0 and lr.prior_marks() is None


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_memory_parameters_are_checked(name):
    for bad in (dict(memory_radius=0.0), dict(memory_radius=math.nan), dict(memory_max=0)):
        with pytest.raises(ValueError):
            learners.make(name, **bad)


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_save_load_keeps_the_memory_and_an_old_file_loads_empty(tmp_path, name):
    lr = learners.make(name, seed=0, map_memory=True)
    lr.note_marks(np.array([[1.0, 2.0], [3.0, 4.0]]))
    lr.save(tmp_path / 'm.npz')
    back = learners.load(tmp_path / 'm.npz')
    np.testing.assert_array_equal(back.prior_marks(), lr.prior_marks())
    # a file written before map_memory has no memory arrays: it loads with an empty memory
    state = {k: v for k, v in lr._get_state().items() if not k.startswith('memory.')}
    old = learners.make(name, seed=0, map_memory=True)
    old._set_state(state)
    assert old.prior_marks() is None
    # a file whose memory holds a NaN is refused, naming itself
    lr.memory_._centers[0, 0] = math.nan
    lr.save(tmp_path / 'bad.npz')
    with pytest.raises(ValueError, match='bad.npz'):
        learners.load(tmp_path / 'bad.npz')


class _Recorder(Learner):
    """A model-zone learner that records the hooks the agent calls."""

    name = 'recorder'
    learns = True
    n_clusters = 0
    vigilance_ = 0.0

    def __init__(self, prior=None):
        self.places, self.marks, self.prior = [], [], prior

    def predict(self, x):
        return np.array([0.5, 0.4, 0.4, 0.1])

    def learn(self, x, award, y=None):
        return None

    def note_place(self, pose, goal):
        self.places.append(goal)

    def note_marks(self, points):
        self.marks.append(np.array(points))

    def prior_marks(self):
        return self.prior


def _run(learner, rules, steps):
    """Drive ``learner`` in a 12 m arena with a wall across the way (test_navigation_boundary's
    driver, which starts with an end_episode); return (world, agent)."""
    spec = scene([box(5.0, 6.0, 0.4, 5.0)], (2.0, 6.0, 0.0), (9.0, 6.0))
    world, _, agent = drive(spec, learner, steps, AgentConfig(rules=rules))
    return world, agent


def test_agent_hands_the_marks_over_and_primes_the_next_map():
    prior = np.array([[3.0, 2.0], [3.0, 2.25]])
    lr = _Recorder(prior)
    assert Agent(lr, AgentConfig(rules='map')).follower.goal_map._n_prior == 2   # at once
    _, agent = _run(lr, 'map', 5)
    assert [len(m) for m in lr.marks] == [0]      # the driver's first end_episode: no marks
    assert agent.follower.goal_map._n_prior == 2
    own = agent.follower.goal_map.episode_marks()
    assert len(own) > 0
    agent.end_episode()
    assert len(lr.marks) == 2
    np.testing.assert_array_equal(lr.marks[1], own)       # the episode's own, not the prior
    assert agent.follower.goal_map._n_prior == 2          # the next episode starts from it
    # a frozen learner uses the memory but is not handed the marks
    _, agent = _run(FrozenLearner(lr), 'map', 5)
    assert agent.follower.goal_map._n_prior == 2
    agent.end_episode()
    assert len(lr.marks) == 2
    # the boundary rule base has no map: nothing is handed over
    _, agent = _run(lr, 'boundary', 5)
    agent.end_episode()
    assert len(lr.marks) == 2


def test_place_situations_hear_the_true_goal_on_the_map():
    """Before 9f note_place got the map's virtual goal (a point that moves with the plan)."""
    for rules in ('map', 'boundary'):
        lr = _Recorder()
        world, _ = _run(lr, rules, 60)
        assert lr.places, rules                 # model-zone decisions were asked
        goal = tuple(float(v) for v in world.goal)
        assert all(g == pytest.approx(goal) for g in lr.places), (rules, lr.places[:3])


def test_9f_conditions_pin_the_map_rule_base():
    for name in ('uhlm_memory', 'uhlm_map', 'qlearning_map', 'td_falcon_map'):
        c = sweep.CONDITIONS[name]
        assert c.controller['rules'] == 'map' and c.critic == sweep.MAZE, name
    mem, abl = sweep.CONDITIONS['uhlm_memory'].controller, sweep.CONDITIONS['uhlm_map'].controller
    assert mem['map_memory'] is True and 'map_memory' not in abl
    assert {k: v for k, v in mem.items() if k != 'map_memory'} == abl


def test_memory_shortens_later_episodes_on_a_tuning_maze_and_frozen_keeps_it():
    """test/worlds/rooms (tuning material): with the memory the later episodes are shorter than
    the map rule base's (which repeats its first episode's exploration every time), and the
    frozen learner from new starts reaches the goal. Measured (seed 0, 4 episodes): 172, 73,
    70, 73 steps with the memory against 172, 96, 95, 94 without."""
    world = os.path.join(WORLDS, 'rooms.yaml')
    runs = {}
    for name in ('rules_map', 'uhlm_memory'):
        cond = sweep.CONDITIONS[name]
        cfg = RunConfig(world=world, episodes=4, seed=0, learner=cond.learner,
                        controller=dict(cond.controller), critic=dict(cond.critic))
        rec, lr = run_headless(cfg)
        runs[name] = (rec, lr)
    steps = {n: [e.steps for e in r.episodes] for n, (r, _) in runs.items()}
    assert steps['uhlm_memory'][0] == steps['rules_map'][0]     # the first episode: no memory
    assert sum(steps['uhlm_memory'][1:]) < 0.85 * sum(steps['rules_map'][1:]), steps
    assert all(e.success for e in runs['uhlm_memory'][0].episodes)
    lr = runs['uhlm_memory'][1]
    n_memory = lr.memory_.n_clusters_
    assert n_memory > 0
    cond = sweep.CONDITIONS['uhlm_memory']
    cfg = RunConfig(world=world, episodes=2, seed=0 + sweep.REPEAT_SEED_OFFSET,
                    learner=cond.learner, controller=dict(cond.controller),
                    critic=dict(cond.critic))
    rec, _ = run_headless(cfg, learner=lr, freeze=True)
    assert lr.memory_.n_clusters_ == n_memory                   # frozen: nothing added
    assert all(e.success for e in rec.episodes)


def test_a_frozen_bug2_is_bug2():
    """FrozenLearner forwards controls_all / act (before 9f a frozen bug2 ran the rule base):
    bug2 learns nothing, so frozen it takes the same episodes as in its learning phase."""
    cfg = RunConfig(world='u_trap', episodes=2, seed=0, learner='bug2')
    learning, _ = run_headless(cfg)
    frozen, _ = run_headless(cfg, freeze=True)
    rules, _ = run_headless(RunConfig(world='u_trap', episodes=2, seed=0, learner='rules'))

    def key(rec):
        return [(e.outcome, e.steps, round(e.path_length, 9)) for e in rec.episodes]
    assert key(frozen) == key(learning)
    assert key(frozen) != key(rules)
