"""The sample-efficiency study: its cells give the headless runner's episodes through
UHLMNav-v0, steps to 90 % and success at t on constructed curves, paired differences with
censoring, the report, and the deep-RL cells (skipped in one line without the [sb3] extra)."""
import math
import os
import subprocess
import sys

import gymnasium as gym
import pytest

from uhlm_ros.experiments import deep_rl
from uhlm_ros.experiments.cells import run_cell, SweepConfig
from uhlm_ros.experiments.efficiency import (curve_points, episode_ends, paired, run_metrics,
                                             steps_to_level, success_at, write_report)
from uhlm_ros.experiments.registry import (Condition, CONDITIONS, GYM_LEARNERS,
                                           HELD_OUT_WORLDS, STUDIES)
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import build_learner, run_learner

STUDY = STUDIES['sample_efficiency']
KEYS = ('outcome', 'steps', 'path_length', 'collisions', 'turns', 'awards_pos', 'awards_neg',
        'clusters_total')
PROJECT = [c for c in STUDY.conditions if CONDITIONS[c].learner not in GYM_LEARNERS]


def _rows(outcomes, steps=10):
    return [dict(success=o, steps=steps) for o in outcomes]


@pytest.mark.parametrize('condition', PROJECT)
def test_cells_give_the_headless_episodes_through_the_gym(condition):
    """A study cell (headless, step budget) and the same learner through UHLMNav-v0 with the
    setting's control (rules none: control='agent'; rules simple: the hybrid) agree episode by
    episode."""
    cond = CONDITIONS[condition]
    config = SweepConfig(conditions=(condition,), worlds=('one_obstacle',), seeds=1, repeat=0,
                         budget=300)
    record = run_cell(config, condition, 'one_obstacle', 3, trajectories=False)
    learn = record['phases']['learn']['episodes']
    assert sum(r['steps'] for r in learn) >= 300
    options = dict(control='agent') if cond.rules == 'none' else dict(control='hybrid',
                                                                      rules=cond.rules)
    # the condition's award too (the aligned rows), as the deep-RL cells pass it
    env = gym.make('UHLMNav-v0', world='one_obstacle', **options, **cond.critic)
    rows, _ = run_learner(env, build_learner(cond.learner, seed=3, **cond.params),
                          len(learn), seed=3)
    assert [[r[k] for k in KEYS] for r in rows] == [[r[k] for k in KEYS] for r in learn]


def test_rules_none_puts_the_learner_in_charge_of_every_step():
    config = SweepConfig(conditions=('mlp_art_rl_agent',), worlds=('one_obstacle',), seeds=1,
                         repeat=0, budget=100)
    from uhlm_ros.experiments.headless import run_headless, RunConfig
    rec, _ = run_headless(RunConfig(world='one_obstacle', episodes=1, seed=0,
                                    learner='mlp_art_rl',
                                    controller=config.controller('mlp_art_rl_agent')))
    modes = {row['mode'] for row in rec.steps.values()}
    assert modes <= {'model', 'maneuver', 'terminal'} and 'model' in modes
    rec, _ = run_headless(RunConfig(world='one_obstacle', episodes=1, seed=0,
                                    learner='mlp_art_rl', controller={'rules': 'simple'}))
    assert {row['mode'] for row in rec.steps.values()} - {'model', 'maneuver', 'terminal'}


def test_a_budget_ends_the_learning_phase_at_the_first_episode_end_past_it():
    config = SweepConfig(conditions=('random_agent',), worlds=('one_obstacle',), seeds=1,
                         repeat=0, budget=500)
    learn = run_cell(config, 'random_agent', 'one_obstacle', 0)['phases']['learn']['episodes']
    ends, _ = episode_ends(learn)
    assert ends[-1] >= 500 and (len(ends) == 1 or ends[-2] < 500)


def test_steps_to_90_reached_never_and_noisy():
    # 19 failures, then successes: the 20-episode window reaches 18/20 at episode 37
    ends, wins = episode_ends(_rows([False] * 19 + [True] * 30, steps=10))
    assert steps_to_level(ends, wins) == 370
    # never: 17 of every 20
    ends, wins = episode_ends(_rows(([True] * 17 + [False] * 3) * 5))
    assert steps_to_level(ends, wins) is None
    # noisy: exactly 18 of 20 counts (90 %), at the end of the first full window
    ends, wins = episode_ends(_rows(([True] * 9 + [False]) * 4))
    assert steps_to_level(ends, wins) == 200
    # fewer episodes than the window: never
    ends, wins = episode_ends(_rows([True] * 19))
    assert steps_to_level(ends, wins) is None
    # uneven episode lengths: the cumulative steps, not the episode count
    rows = [dict(success=True, steps=s) for s in range(1, 21)]
    assert steps_to_level(*episode_ends(rows)) == sum(range(1, 21))


def test_success_at_uses_the_episodes_ended_by_then():
    ends, wins = episode_ends(_rows([False] * 10 + [True] * 30, steps=100))
    assert math.isnan(success_at(ends, wins, 50))            # no episode ended yet
    assert success_at(ends, wins, 100) == 0.0
    assert success_at(ends, wins, 1500) == pytest.approx(5 / 15)   # 15 ended, 5 won
    assert success_at(ends, wins, 3000) == pytest.approx(1.0)       # last 20: all won
    assert success_at(ends, wins, 2999) == pytest.approx(19 / 20)
    assert math.isnan(success_at(ends, wins, 10 ** 6, budget=4000))  # beyond the budget
    assert curve_points(1000, n=5, start=10) == [10, 32, 100, 316, 1000]


def test_paired_differences_put_the_budget_in_for_censored_runs():
    metrics = {('a', 'w', 0): dict(steps_to_90=1000, success_final=1.0),
               ('a', 'w', 1): dict(steps_to_90=2000, success_final=0.9),
               ('b', 'w', 0): dict(steps_to_90=None, success_final=0.0),
               ('b', 'w', 1): dict(steps_to_90=4000, success_final=0.5)}
    cmp = paired(metrics, 'a', 'b', 'steps_to_90', ['w'], budget=5000)
    assert cmp['n'] == 2 and cmp['mean'] == pytest.approx(-3000.0)
    assert cmp['censored'] == (0, 1)
    cmp = paired(metrics, 'a', 'b', 'success_final', ['w'], budget=5000)
    assert cmp['mean'] == pytest.approx(0.7) and cmp['censored'] == (0, 0)


def _record(condition, seed, outcomes, held=()):
    learn = [dict(success=o, steps=50, outcome='goal' if o else 'timeout') for o in outcomes]
    phases = dict(learn=dict(episodes=learn),
                  frozen=dict(episodes=[dict(success=True, steps=50)]))
    if held:
        phases['held_out'] = dict(episodes=[dict(success=o, steps=50, eval_world=w)
                                            for w, o in held])
    return dict(condition=condition, world='one_obstacle', seed=seed, phases=phases)


def test_run_metrics_and_report(tmp_path):
    rec = _record('uhlm_agent', 0, [False] * 5 + [True] * 40,
                  held=[('u_trap', True), ('u_trap', False), ('maze', False)])
    m = run_metrics(rec, budget=2250)
    assert m['steps_to_90'] == 50 * 23 and m['success_final'] == 1.0
    assert m['held_out'] == pytest.approx(0.25)             # (0.5 + 0.0) / 2 worlds
    assert m['frozen'] == 1.0 and math.isnan(m['success_at_50000'])
    assert math.isnan(m['success_at_10000'])       # beyond the budget
    config = SweepConfig(conditions=('uhlm_agent', 'random_agent'), worlds=('one_obstacle',),
                         seeds=2, budget=2250, repeat=1)
    records = [rec, _record('uhlm_agent', 1, [True] * 45)] + [
        _record('random_agent', s, [False] * 45) for s in (0, 1)]
    path = write_report(str(tmp_path), config, records, STUDY, command='test')
    text = open(path).read()
    assert '| uhlm_agent | 1.1k (2/2 reached)' in text
    assert '| random_agent | not reached (0/2)' in text
    assert 'uhlm_agent better' in text
    for name in ('efficiency.csv', 'curves.csv', 'efficiency_curves.png'):
        assert os.path.getsize(os.path.join(str(tmp_path), name)) > 0


def test_deep_rl_conditions_are_checked_in_one_line():
    with pytest.raises(ValueError, match=r'condition x \(learner sb3_dqn\).*learning_rate'):
        Condition('x', 'sample_efficiency', 'sb3_dqn', 'none', 'x', {'learning_rate': -1.0})
    with pytest.raises(ValueError, match='bug2 never asks'):
        Condition('x', 'sample_efficiency', 'sb3_ppo', 'bug2', 'x')
    hyper, options = deep_rl.split_params('sb3_dqn', {'train_freq': 1, 'visibility': 'off'})
    assert hyper['train_freq'] == 1 and hyper['gradient_steps'] == 1
    assert options == {'visibility': 'off'}
    assert deep_rl.env_options(CONDITIONS['sb3_dqn_simple']) == dict(control='hybrid',
                                                                     rules='simple')


def test_without_sb3_the_study_skips_its_cells_in_one_line(tmp_path):
    code = ('import sys; sys.modules["stable_baselines3"] = None; '
            'from uhlm_ros.experiments.cli import main; sys.exit(main(sys.argv[1:]))')
    proc = subprocess.run(
        [sys.executable, '-c', code, '--study', 'sample_efficiency', '--conditions',
         'random_agent,sb3_dqn_agent,sb3_ppo_simple', '--worlds', 'one_obstacle',
         '--seeds', '1', '--budget', '100', '--repeat', '0', '--no-progress', '--out',
         str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    skips = [line for line in proc.stdout.splitlines() if 'skipping' in line]
    assert len(skips) == 1 and 'sb3_dqn_agent, sb3_ppo_simple' in skips[0]
    assert 'Stable-Baselines3 is not installed' in skips[0]
    text = open(os.path.join(str(tmp_path), 'report.md')).read()
    assert '| random_agent |' in text and '| sb3_dqn_agent |' not in text


@pytest.mark.sb3
def test_a_tiny_sb3_cell_runs_where_the_extra_is_installed():
    pytest.importorskip('stable_baselines3')
    config = SweepConfig(conditions=('sb3_dqn_agent', 'sb3_ppo_simple'),
                         worlds=('one_obstacle',), seeds=1, repeat=1, budget=300,
                         held_out=('u_trap',))
    for condition in config.conditions:
        record = run_cell(config, condition, 'one_obstacle', 0)
        learn = record['phases']['learn']['episodes']
        assert sum(r['steps'] for r in learn) >= 300
        assert len(record['phases']['frozen']['episodes']) == 1
        assert [r['eval_world'] for r in record['phases']['held_out']['episodes']] == \
            ['u_trap']


def test_freeze_modes_agree_for_a_learner_that_neither_learns_nor_explores():
    from uhlm_ros.experiments.diagnose import FREEZE_MODES, freeze_modes
    modes = freeze_modes('rules_simple', seed=0, budget=200, episodes=3)
    assert tuple(modes) == FREEZE_MODES and len(set(modes.values())) == 1
    assert 0 < modes['frozen, greedy'] <= 3            # the simple rules reach this goal


def test_freeze_modes_run_their_episodes_in_the_evaluation_world():
    """Learned in one world, the four modes' episodes run in another (eval_world), with the
    learned state: the simple rules, which reach one_obstacle's goal, never leave u_trap's U."""
    from uhlm_ros.experiments.diagnose import FREEZE_MODES, freeze_mode_records
    recs = freeze_mode_records('rules_simple', seed=0, budget=200, episodes=2,
                               eval_world='u_trap')
    assert tuple(recs) == FREEZE_MODES
    for rec in recs.values():
        assert len(rec.episodes) == 2
        assert not any(e.outcome == 'goal' for e in rec.episodes)
    home = freeze_mode_records('rules_simple', seed=0, budget=200, episodes=2)

    def starts(runs):
        return {m: [r['x'] for r in rec.episode_rows(rec.episodes[0].episode)][:1]
                for m, rec in runs.items()}
    assert starts(recs) != starts(home)


def test_motion_tells_an_episode_confined_on_the_spot_from_one_that_travels():
    from uhlm_ros.experiments.diagnose import CONFINED_RADIUS, motion, motion_summary
    from uhlm_ros.runlog import RunRecorder
    rec = RunRecorder()
    key = 0
    # episode 0 circles a 0.3 m circle, turning LEFT, RIGHT, LEFT, ...; episode 1 drives a
    # straight 10 m, turning LEFT, LEFT, RIGHT, RIGHT (1 reversal in 3 pairs), to the goal
    for k in range(40):
        a = 2 * math.pi * k / 10
        rec.decision(key, 0, k, key * 0.1, (0.3 * math.cos(a), 0.3 * math.sin(a), 0.0), 'model',
                     1 + k % 2, 0.1, 0.0, 0, 0.5)
        rec.award(key, -1 if k in (30, 31) else k % 2)     # 2 of the second half's 20 punished
        key += 1
    rec.episode_end(0, 'timeout', 40, 4.0, 7.5, 12, (5.0, 5.0))
    for k, act in enumerate((1, 1, 2, 2, 0, 0, 0, 0, 0, 0)):
        rec.decision(key, 1, k, key * 0.1, (k * 1.0, 0.0, 0.0), 'model', act, 0.1, 0.0, 0, 0.5)
        key += 1
    rec.episode_end(1, 'goal', 10, 1.0, 9.0, 0, (10.0, 0.0))
    m = motion(rec)
    assert [e['outcome'] for e in m] == ['timeout', 'goal']
    assert m[0]['radius'] == pytest.approx(0.3) and m[0]['reversals'] == 1.0
    assert m[0]['contacts'] == 12 and m[0]['punished'] == pytest.approx(0.1)
    assert m[1]['contacts'] == 0 and m[1]['punished'] == 0.0       # no award recorded
    # the second half of the straight run spans x 5..9: 2 m either side of its centroid
    assert m[1]['radius'] == pytest.approx(2.0) and m[1]['reversals'] == pytest.approx(1 / 3)
    s = motion_summary(m)
    assert (s['goals'], s['timeouts'], s['collisions'], s['confined']) == (1, 1, 0, 1)
    assert s['radius'] == pytest.approx(0.3) and s['radius'] < CONFINED_RADIUS
    assert s['reversals'] == pytest.approx((1.0 + 1 / 3) / 2)
    assert s['contacts'] == 12 and s['punished'] == pytest.approx(0.1)
    assert math.isnan(motion_summary(m[1:])['radius'])     # nothing failed


def test_the_in_charge_tuning_grid_gives_each_learner_the_same_candidates_and_budget():
    from uhlm_ros.experiments import tune
    from uhlm_ros.experiments.registry import DQN_TUNED, PPO_TUNED, UHLM_PRIOR
    counts = {}
    for learner, params, critic in tune.IN_CHARGE_GRID:
        counts[learner] = counts.get(learner, 0) + 1
        assert critic == {}
        Condition('candidate', 'sample_efficiency', learner, 'none', 'x', dict(params))
    assert counts == {'uhlm': 10, 'sb3_dqn': 10, 'sb3_ppo': 10}
    # the registry's choices are candidates of the grid
    assert ('uhlm', UHLM_PRIOR, {}) in tune.IN_CHARGE_GRID
    assert ('sb3_dqn', DQN_TUNED, {}) in tune.IN_CHARGE_GRID
    assert ('sb3_ppo', PPO_TUNED, {}) in tune.IN_CHARGE_GRID
    assert set(tune.IN_CHARGE_WORLDS).isdisjoint(HELD_OUT_WORLDS)
    with pytest.raises(ValueError, match='held-out'):
        tune.in_charge_detail('random', {}, worlds=('u_trap',), seeds=(100,), budget=100)


@pytest.mark.parametrize('award', ['paper', 'aligned'])
def test_the_registry_ships_each_learners_best_candidate_of_the_in_charge_tuning(award):
    import json
    from uhlm_ros.experiments import registry, tune
    name = {'paper': 'tuning_in_charge.json', 'aligned': 'tuning_in_charge_aligned.json'}[award]
    with open(os.path.join(os.path.dirname(__file__), '..', 'docs', name)) as f:
        results = json.load(f)['results']
    shipped = {'paper': {'uhlm': registry.UHLM_PRIOR, 'sb3_dqn': registry.DQN_TUNED,
                         'sb3_ppo': registry.PPO_TUNED},
               'aligned': shipped_aligned(registry)}[award]
    for learner, params in shipped.items():
        mine = [r for r in results if r['learner'] == learner]
        assert len(mine) == 10 and all(r['critic'] == registry.AWARDS[award] for r in mine)
        assert min(mine, key=tune.rank_key)['controller'] == params, learner
    for cond in registry.ALIGNED_CONDITIONS:
        c = registry.CONDITIONS[cond]
        assert c.rules == 'none' and c.critic == registry.ALIGNED_AWARD
        assert c.params == shipped_aligned(registry)[c.learner]


def shipped_aligned(registry):
    return {'uhlm': registry.UHLM_ALIGNED, 'sb3_dqn': registry.DQN_ALIGNED,
            'sb3_ppo': registry.PPO_ALIGNED}


def test_an_in_charge_candidate_learns_from_the_award_it_is_given(monkeypatch):
    from uhlm_ros.experiments import tune
    from uhlm_ros.experiments.registry import ALIGNED_AWARD, AWARDS
    assert AWARDS == {'paper': {}, 'aligned': ALIGNED_AWARD}
    seen = []
    real = tune.run_headless

    def spy(cfg, **kw):
        seen.append(dict(cfg.critic))
        return real(cfg, **kw)
    monkeypatch.setattr(tune, 'run_headless', spy)
    tune.in_charge_detail('rules', {}, seeds=(100,), budget=50)
    tune.in_charge_detail('rules', {}, seeds=(100,), budget=50, critic=ALIGNED_AWARD)
    assert seen == [{}, ALIGNED_AWARD]


def test_an_in_charge_candidate_is_scored_by_its_last_episodes_after_the_budget():
    from uhlm_ros.experiments import tune
    detail = tune.in_charge_detail('rules', {}, seeds=(100,), budget=600)
    # goal seeking alone, in charge, does not get round one_obstacle's obstacle
    assert detail['success'] == 0.0 and detail['steps'] == 600
    assert detail['per_world'] == {'one_obstacle': 0.0}
