"""Critic award components, terminal events paired by stamp, real-valued awards downstream."""
import math

import numpy as np
import pytest

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.learners import make as make_learner
from uhlm_ros.navigation.award import (Award, AwardConfig, COMPONENTS, Critic, EventPairer,
                                       step_components)
from uhlm_ros.params import award_config, check_values, CRITIC_PARAMS

GOAL = (10.0, 0.0)


def judge(critic, key, x, visible=False):
    return critic.observe(key, (x, 0.0, 0.0), GOAL, visible)


def test_default_components_are_exactly_the_paper():
    critic = Critic(AwardConfig())
    judge(critic, 0, 0.0)
    a = judge(critic, 1, 0.25)
    assert a.value == 1 and isinstance(a.value, int)
    assert set(a.components) == set(COMPONENTS)
    a = judge(critic, 2, 0.0)
    assert a.value == -1 and isinstance(a.value, int)
    a = judge(critic, 3, 0.0, visible=True)            # no move, visible: tiebreak +1
    assert a.value == 1


def test_no_progress_and_step_cost_add_up():
    cfg = AwardConfig(no_progress_award=-1.0, step_cost=0.1)
    critic = Critic(cfg)
    judge(critic, 0, 0.0)
    spin = judge(critic, 1, 0.0, visible=True)         # a turn in place with the goal in view
    assert spin.components['progress'] == 1 and spin.components['no_progress'] == -1.0
    assert spin.value == pytest.approx(-0.1)
    move = judge(critic, 2, 0.25)
    assert move.components['no_progress'] == 0.0 and move.value == pytest.approx(0.9)
    assert move.value == pytest.approx(sum(move.components.values()))


def test_goal_event_before_the_observation_is_merged():
    cfg = AwardConfig(goal_award=10.0)
    pairer = EventPairer(cfg)
    critic = Critic(cfg)
    judge(critic, 100, 0.0)
    assert pairer.event(200, 'goal') is None           # the terminal observation is key 200
    merged = pairer.judged(200, judge(critic, 200, 0.25))
    assert merged.key == 100                           # stamped to the step it judges
    assert merged.components['goal'] == 10.0 and merged.value == pytest.approx(11.0)


def test_goal_event_after_the_observation_is_a_supplement_with_the_same_stamp():
    cfg = AwardConfig(goal_award=10.0, collision_award=-2.0)
    pairer = EventPairer(cfg)
    critic = Critic(cfg)
    judge(critic, 100, 0.0)
    out = pairer.judged(200, judge(critic, 200, 0.25))
    assert out.value == 1 and out.components['goal'] == 0.0
    late = pairer.event(200, 'goal')                   # /episode arrives after the observation
    assert isinstance(late, Award) and late.key == 100 and late.value == 10.0
    assert late.components['goal'] == 10.0 and late.components['progress'] == 0.0
    assert pairer.event(200, 'goal') is None           # a duplicate event adds nothing
    assert pairer.event(200, 'collision').value == -2.0
    # an event for an observation not judged yet waits for it, and only for it
    assert pairer.event(300, 'collision') is None
    other = pairer.judged(250, Award(200, 1, 0.2, False, step_components(0.2, False, cfg)))
    assert other.components['collision'] == 0.0
    mine = pairer.judged(300, Award(250, 1, 0.2, False, step_components(0.2, False, cfg)))
    assert mine.components['collision'] == -2.0 and mine.value == pytest.approx(-1.0)


def test_events_with_zero_award_change_nothing():
    pairer = EventPairer(AwardConfig())
    assert pairer.event(5, 'goal') is None and pairer.event(5, 'collision') is None
    a = pairer.judged(5, Award(4, 1, 0.2, False, None))
    assert a.value == 1
    with pytest.raises(ValueError):
        pairer.event(5, 'timeout')


def test_award_parameters_are_checked():
    with pytest.raises(ValueError):
        AwardConfig(goal_award=math.inf)
    with pytest.raises(ValueError):
        check_values(CRITIC_PARAMS, {'step_cost': math.nan})
    cfg = award_config(check_values(CRITIC_PARAMS, {'goal_award': 5, 'collision_award': -1.0}))
    assert cfg.goal_award == 5.0 and cfg.collision_award == -1.0


def test_paper_models_get_the_sign_and_q_learning_the_real_award():
    learner = make_learner('mlp', seed=0)
    seen = []
    learner.model.learn = lambda x, a, y=None: seen.append(a)
    learner.learn(np.zeros(15), 0.3, np.ones(4))
    learner.learn(np.zeros(15), -7.5, np.ones(4))
    learner.learn(np.zeros(15), 0.0, np.ones(4))
    assert seen == [1, -1, 0]
    q = make_learner('qlearning', seed=0)
    y = q.predict(np.zeros(15))
    q.learn(np.zeros(15), 2.5, y)
    q.end_episode()
    assert q.q_.max() == pytest.approx(0.2 * 2.5)
    with pytest.raises(ValueError):
        q.learn(np.zeros(15), math.nan, y)


def test_headless_goal_award_lands_on_the_last_step():
    base = RunConfig(world='one_obstacle', episodes=2, seed=0, learner='rules')
    plain, _ = run_headless(base)
    cfg = RunConfig(world='one_obstacle', episodes=2, seed=0, learner='rules',
                    critic={'goal_award': 10.0})
    rec, _ = run_headless(cfg)
    successes = sum(e.success for e in rec.episodes)
    assert successes >= 1
    assert rec.award_components['goal'] == pytest.approx(10.0 * successes)
    # the same trajectories: rules do not learn, only the awards differ
    assert [e.steps for e in rec.episodes] == [e.steps for e in plain.episodes]
    for e in rec.episodes:
        rows = [r for r in rec.episode_rows(e.episode) if r['award'] != '']
        last = rows[-1]['award']
        assert (last > 10.0 - 1.0 - 1e-9) == e.success
    summary = rec.summary()
    assert summary['award_components']['goal'] == pytest.approx(10.0 * successes)
    assert summary['award_parameters']['goal_award'] == 10.0
    assert summary['award_parameters']['step_cost'] == 0.0
    assert plain.summary()['award_parameters']['goal_award'] == 0.0


def test_components_record_round_trips_and_refuses_bad_values():
    from uhlm_ros.navigation.award import (Award, COMPONENTS, components_from_values,
                                           components_values)
    comps = dict(progress=1, no_progress=0.0, step_cost=-0.25, goal=10.0, collision=0.0)
    award = Award(7, 10.75, 0.1, True, comps)
    values = dict(components_values(award))
    assert set(values) == set(COMPONENTS) | {'total'} and float(values['total']) == 10.75
    assert components_from_values(values) == pytest.approx(comps)
    assert components_from_values(dict(values, goal='nan')) is None
    assert components_from_values(dict(values, goal='x')) is None
    missing = dict(values)
    del missing['collision']
    assert components_from_values(missing) is None


def test_graph_params_record_every_award_component():
    from uhlm_ros.graph.cli import build_params, parse_args
    args = parse_args(['--set', 'critic_node.goal_award=5.0'])
    critic = build_params(args, '/tmp/m.npz')['critic_node']['ros__parameters']
    assert critic['goal_award'] == 5.0 and critic['use_sim_time'] is True
    for name in ('visibility', 'no_progress_award', 'step_cost', 'collision_award'):
        assert name in critic
    assert critic['step_cost'] == 0.0 and critic['visibility'] == 'tiebreak'


def test_graph_params_set_the_start_up_gates_unless_overridden():
    """uhlm-graph: the sim waits for both readers of scan and odom, the controller for the
    critic's award writer; a --set override wins."""
    from uhlm_ros.graph.cli import build_params, parse_args
    params = build_params(parse_args([]), '/tmp/m.npz')
    # the monitor's bag readers are the third (counted, so that the critic is among them)
    assert params['sim_node']['ros__parameters']['startup_readers'] == 3
    params = build_params(parse_args(['--no-bag']), '/tmp/m.npz')
    assert params['sim_node']['ros__parameters']['startup_readers'] == 2
    params = build_params(parse_args(['--no-bag', '--foxglove']), '/tmp/m.npz')
    assert params['sim_node']['ros__parameters']['startup_readers'] == 3
    assert params['controller_node']['ros__parameters']['startup_wait'] == 2.0
    args = parse_args(['--set', 'sim_node.startup_readers=1',
                       '--set', 'controller_node.startup_wait=0.0'])
    params = build_params(args, '/tmp/m.npz')
    assert params['sim_node']['ros__parameters']['startup_readers'] == 1
    assert params['controller_node']['ros__parameters']['startup_wait'] == 0.0
