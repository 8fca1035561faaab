"""UHLMNav-v0: Gymnasium's checker, parity with the headless runner, seeds, options, episode
ends, spaces and rendering."""
import math
import os
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import numpy as np
import pytest

from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym import OptionError
from uhlm_ros.gym.env import ENV_OPTIONS, NODE_ONLY, SIM_OPTIONS
from uhlm_ros.learners.base import Learner

ROOT = os.path.join(os.path.dirname(__file__), '..')
# The runner with the model zone everywhere, as control='agent' (with the simple rule base:
# the boundary follower has zones of its own).
EVERYWHERE = dict(obstacle_near=0.0, obstacle_far=0.0, target_far=1000.0, rules='simple')


class Scripted(Learner):
    """A learner that answers each model-zone call with the next action of a fixed list."""

    name = 'scripted'
    learns = False

    def __init__(self, actions):
        self.actions = iter(actions)
        self.asked = []

    def predict(self, x):
        self.asked.append(np.array(x))
        y = np.zeros(4)
        y[next(self.actions)] = 1.0
        return y

    def learn(self, x, award, y=None):
        return None


def _actions(n=5000, seed=11):
    return [int(a) for a in np.random.default_rng(seed).integers(0, 4, size=n)]


def _play(env, actions, episodes, seed, asked=None):
    """Drive the environment with ``actions`` like the headless runner drives Scripted: poses
    of every returned observation, rewards and infos (the reset's first) per episode; the
    observations at which the agent was asked go to ``asked``."""
    it = iter(actions)
    asked = [] if asked is None else asked
    out = []
    for e in range(episodes):
        obs, info = env.reset(seed=seed) if e == 0 else env.reset()
        poses, rewards, infos = [tuple(info['pose'])], [], [info]
        done = info['outcome'] is not None
        while not done:
            asked.append(obs)
            obs, reward, terminated, truncated, info = env.step(next(it))
            assert obs in env.observation_space
            poses.append(tuple(info['pose']))
            rewards.append(reward)
            infos.append(info)
            done = terminated or truncated
        if info['model_zone']:
            asked.append(obs)
            next(it)     # the runner asks its learner at the terminal observation too
        out.append((poses, rewards, infos))
    return out


def _rows(recorder, episode):
    return recorder.episode_rows(episode)


@pytest.mark.parametrize('kwargs', [{}, dict(control='hybrid'), dict(observation='scan'),
                                    dict(action='twist', stop_on_collision=True)])
def test_check_env_passes_without_warnings(kwargs):
    env = gym.make('UHLMNav-v0', render_mode='rgb_array', episode_timeout=20.0, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize('world,sim', [('one_obstacle', {}),
                                       ('cluttered', dict(noise_std=0.05, n_beams=36))])
def test_agent_control_equals_headless_runner_step_for_step(world, sim):
    """Every step: the model zone everywhere in the runner (no rule or goal-seeking zone), the
    same scripted actions; poses, awards and episode figures are equal, bit for bit."""
    actions = _actions()
    config = RunConfig(world=world, episodes=3, seed=7, sim=dict(sim, episode_timeout=40.0),
                       controller=EVERYWHERE)
    rec, _ = run_headless(config, learner=Scripted(actions))
    env = gym.make('UHLMNav-v0', world=world, episode_timeout=40.0, **sim)
    played = _play(env, actions, 3, seed=7)
    for e, (poses, rewards, infos) in enumerate(played):
        rows = _rows(rec, e)
        assert all(r['mode'] in ('model', 'terminal') for r in rows)
        assert poses == [(r['x'], r['y'], r['yaw']) for r in rows]
        assert rewards == [float(r['award']) for r in rows[:-1]]
        assert [i['award']['decision'] for i in infos[1:]] == rewards
        head = rec.episodes[e]
        row = infos[-1]['episode_row']
        for k in ('outcome', 'steps', 'path_length', 'collisions', 'turns', 'awards_pos',
                  'awards_neg', 'straight_line'):
            assert row[k] == getattr(head, k), k
    assert sum(len(p[1]) for p in played) > 100


def test_hybrid_control_equals_headless_runner_step_for_step():
    """The paper's hybrid: rules and goal seeking act inside step(); the Gymnasium agent is
    asked exactly where the runner asks its learner (the same 15-vectors, bit for bit), and a
    step's reward is the sum of the runner's awards of the periods it spans."""
    actions = _actions(seed=3)
    config = RunConfig(world='one_obstacle', episodes=3, seed=2, sim=dict(episode_timeout=60.0))
    scripted = Scripted(actions)
    rec, _ = run_headless(config, learner=scripted)
    env = gym.make('UHLMNav-v0', control='hybrid', world='one_obstacle', episode_timeout=60.0)
    asked = []
    played = _play(env, actions, 3, seed=2, asked=asked)
    assert len(asked) == len(scripted.asked) > 30
    assert all(np.array_equal(a, b) for a, b in zip(asked, scripted.asked))
    modes = set()
    for e, (poses, rewards, infos) in enumerate(played):
        rows = _rows(rec, e)
        assert [r['step'] for r in rows] == list(range(len(rows)))
        modes.update(r['mode'] for r in rows)
        # An observation after s control periods is the runner's row s.
        at = [i['steps'] for i in infos]
        assert poses == [(rows[s]['x'], rows[s]['y'], rows[s]['yaw']) for s in at]
        for j, (a, b) in enumerate(zip(at[:-1], at[1:])):
            info = infos[j + 1]
            awards = [float(r['award']) for r in rows[a:b] if r['award'] != '']
            assert rewards[j] == sum(awards)
            assert info['periods'] == b - a
            assert info['award']['decision'] == float(rows[a]['award'])
            assert info['accepted'] == (rows[a]['mode'] == 'model')
        assert infos[-1]['episode_row']['turns'] == rec.episodes[e].turns
    assert {'model', 'goal_seek', 'rule'} <= modes


def test_reset_is_deterministic_by_seed_and_continues_the_runner_sequence():
    env = gym.make('UHLMNav-v0')
    obs_a, info_a = env.reset(seed=5)
    steps_a = [env.step(a)[0] for a in (0, 1, 2, 0)]
    obs_b, info_b = env.reset(seed=5)
    steps_b = [env.step(a)[0] for a in (0, 1, 2, 0)]
    assert np.array_equal(obs_a, obs_b) and np.array_equal(info_a['pose'], info_b['pose'])
    assert all(np.array_equal(a, b) for a, b in zip(steps_a, steps_b))
    other, _ = env.reset(seed=6)
    assert not np.array_equal(other, obs_a)
    # reset() without a seed starts the World's next episode: the runner's episode 1.
    env.reset(seed=5)
    _, info = env.reset()
    rec, _ = run_headless(RunConfig(episodes=2, seed=5, learner='rules',
                                    sim=dict(episode_timeout=1.0)))
    first = _rows(rec, 1)[0]
    assert tuple(info['pose']) == (first['x'], first['y'], first['yaw'])
    assert info['episode_number'] == 1


@pytest.mark.parametrize('kwargs,match', [
    (dict(world='/nonexistent/world.yaml'), r'world .*world\.yaml.*cannot read'),
    (dict(world='no_such_world'), 'no such shipped world'),
    (dict(observation='pixels'), 'observation must be one of'),
    (dict(action='box'), 'action must be one of'),
    (dict(colour='red'), r'unknown option\(s\) colour'),
    (dict(n_beams=0), 'n_beams must be >= 1'),
    (dict(n_beams=2.5), 'n_beams must be of type int'),
    (dict(range_min=7.0), r'range_min \(7\) must be < range_max'),
    (dict(visibility='maybe'), 'visibility must be one of'),
    (dict(obstacle_near=0.5), "obstacle_near only applies with control='hybrid'"),
    (dict(control='hybrid', obstacle_near=2.0), 'obstacle_far must be >= obstacle_near'),
    (dict(action='twist', linear_speed=0.3), "linear_speed only applies with action"),
    (dict(action='twist', control='hybrid'), "action='twist' needs control='agent'"),
    (dict(render_mode='ansi'), 'render_mode'),
])
def test_bad_option_is_one_clear_error_at_make(kwargs, match):
    with pytest.raises(OptionError, match=match) as err, warnings.catch_warnings():
        warnings.simplefilter('ignore')      # gymnasium's own note on an unknown render mode
        gym.make('UHLMNav-v0', **kwargs)
    message = str(err.value)
    assert message.startswith('UHLMNav-v0: ') and '\n' not in message


def test_bad_world_file_names_the_field(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: bad\nsize: [10, 10]\nrobot: {radius: 0.2, start: [1, 1, 0]}\n'
                   'goal: {position: [5, 5], radius: 0.5}\nobstacles: []\nwind: 3\n')
    with pytest.raises(OptionError, match='wind'):
        gym.make('UHLMNav-v0', world=str(bad))


def _world(tmp_path, obstacles='[]', goal='[6.0, 2.0]'):
    path = tmp_path / 'w.yaml'
    path.write_text(textwrap.dedent('''\
        name: lane
        size: [10.0, 4.0]
        robot: {radius: 0.2, start: [2.0, 2.0, 0.0], start_jitter: [0.0, 0.0, 0.0]}
        goal: {position: %s, radius: 0.5}
        obstacles: %s
        ''' % (goal, obstacles)))
    return str(path)


def test_goal_terminates_timeout_truncates(tmp_path):
    env = gym.make('UHLMNav-v0', world=_world(tmp_path))
    env.reset(seed=0)
    for k in range(40):
        obs, reward, terminated, truncated, info = env.step(0)     # keep: straight ahead
        assert reward == 1.0                                       # closer every step
        if terminated:
            break
    assert terminated and not truncated and info['outcome'] == 'goal'
    assert info['episode_row']['success'] is True
    # 3.5 m at 0.5 m/s in 0.5 s periods: the goal circle (0.5 m) is reached in step 14.
    assert k + 1 == 14
    with pytest.raises(RuntimeError, match='reset'):
        env.step(0)
    env = gym.make('UHLMNav-v0', world=_world(tmp_path), episode_timeout=2.0)
    env.reset(seed=0)
    ends = [env.step(3)[2:4] for _ in range(4)]                   # turn in place
    assert ends == [(False, False)] * 3 + [(False, True)]


def test_collision_terminates_only_with_stop_on_collision(tmp_path):
    world = _world(tmp_path, obstacles='[{type: box, center: [3.5, 2.0], size: [0.4, 4.0]}]')
    for stop in (True, False):
        env = gym.make('UHLMNav-v0', world=world, stop_on_collision=stop, episode_timeout=10.0)
        env.reset(seed=0)
        outcomes = []
        for _ in range(20):
            _, _, terminated, truncated, info = env.step(0)
            outcomes.append(info['collided'])
            if terminated or truncated:
                break
        assert any(outcomes)
        assert terminated is stop and info['outcome'] == ('collision' if stop else 'timeout')


def test_episode_that_ends_inside_reset_is_reported_by_the_first_step(tmp_path):
    """Goal seeking alone reaches the goal (hybrid, target_far 0): no decision is asked for;
    the first step reports the end and ignores its action."""
    env = gym.make('UHLMNav-v0', world=_world(tmp_path, goal='[8.0, 2.0]'), control='hybrid',
                   target_far=0.0)
    obs, info = env.reset(seed=0)
    assert info['outcome'] == 'goal' and info['steps'] > 5
    _, reward, terminated, truncated, info2 = env.step(2)
    assert terminated and not truncated and reward == info['award']['value'] > 0
    with pytest.raises(RuntimeError):
        env.step(2)


def test_twist_action_is_a_scaled_command_for_one_period(tmp_path):
    from sim_node.world import World
    env = gym.make('UHLMNav-v0', world=_world(tmp_path), action='twist')
    env.reset(seed=0)
    world = World(_world(tmp_path), seed=0)
    world.reset()
    for a in ([0.5, 0.0], [1.0, 0.25], [-0.2, -1.0], [3.0, 0.0]):
        _, _, _, _, info = env.step(np.array(a, dtype=np.float32))
        f32 = np.float32(a)
        lin, ang = min(float(f32[0]), 1.0) * 1.0, float(f32[1]) * 2.0 * math.pi
        world.step(lin, ang)
        assert np.allclose(info['pose'][:2], world.pose[:2], atol=1e-12)
        assert info['periods'] == 1
    _, _, _, _, info = env.step(np.array([np.nan, 0.0], dtype=np.float32))
    assert info['invalid_command']


def test_scan_observation_is_the_scan_and_the_goal_geometry(tmp_path):
    env = gym.make('UHLMNav-v0', world=_world(tmp_path), observation='scan', n_beams=24)
    obs, info = env.reset(seed=0)
    assert obs.shape == (27,) and obs in env.observation_space
    # The robot at (2, 2) facing +x in a 10 x 4 box: the beam straight ahead (index 12 of 24)
    # sees nothing within 6 m (+inf -> range_max); the beam to the left (index 18) the wall.
    assert obs[12] == pytest.approx(6.0) and obs[18] == pytest.approx(2.0, abs=1e-6)
    assert obs[24] == pytest.approx(4.0) and obs[25] == pytest.approx(0.0)
    assert obs[26] == pytest.approx(0.0)


def test_a_turn_spanning_two_periods_is_one_step(tmp_path):
    """With max_angular pi rad/s a 180-degree turn takes two control periods: the agent decides
    once, the step's reward sums both periods' awards."""
    env = gym.make('UHLMNav-v0', world=_world(tmp_path), max_angular=math.pi)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(3)
    assert info['periods'] == 2 and info['award']['periods'] == 2
    assert info['pose'][2] == pytest.approx(math.pi) or info['pose'][2] == pytest.approx(-math.pi)
    # In place: no measurable move; the target is visible (tiebreak): +1 for each period.
    assert reward == 2.0 and info['award']['decision'] == 1.0


def test_render_rgb_array(tmp_path):
    env = gym.make('UHLMNav-v0', world=_world(tmp_path), render_mode='rgb_array')
    env.reset(seed=0)
    first = env.render()
    for _ in range(5):
        env.step(0)
    later = env.render()
    assert first.shape == later.shape and first.shape[2] == 3 and first.dtype == np.uint8
    assert not np.array_equal(first, later)       # the robot moved and left a trail
    plain = gym.make('UHLMNav-v0')
    plain.reset(seed=0)
    assert plain.render() is None


def test_registered_by_import_and_by_module_prefix():
    code = ('import gymnasium as gym; env = gym.make("uhlm_ros.gym:UHLMNav-v0"); '
            'print(env.reset(seed=1)[0].shape)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == '(15,)', proc.stderr


def test_gym_package_imports_no_rclpy():
    code = ('import sys; import uhlm_ros.gym, uhlm_ros.gym.adapter; '
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rcl_interfaces", "sensor_msgs", "geometry_msgs")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_option_documented_with_its_default():
    """The environment's and the sim's options in docs/gym.md; the controller's and the
    critic's are the nodes' parameters (msg_docs, test_msg_docs), those that do not apply are
    named."""
    import re
    with open(os.path.join(ROOT, 'docs', 'gym.md')) as f:
        text = f.read()
    for name in NODE_ONLY:
        assert '`%s`' % name in text, 'docs/gym.md: %s (not an option) is not named' % name
    for p in ENV_OPTIONS + SIM_OPTIONS:
        row = re.search(r'^\| `%s` \|[^\n]*' % re.escape(p.name), text, re.M)
        assert row, 'docs/gym.md: option %s is not documented' % p.name
        default = '%.6g' % p.default if isinstance(p.default, float) else str(p.default)
        assert '`%s`' % default in row.group(0), 'default of %s is not %s' % (p.name, default)


def test_gymnasium_entry_point_registers():
    from importlib.metadata import entry_points
    found = [ep for ep in entry_points(group='gymnasium.envs') if ep.name == 'uhlm_ros']
    assert len(found) == 1 and found[0].value == 'uhlm_ros.gym:register_envs'
    register = found[0].load()
    gym.registry.pop('UHLMNav-v0')
    register()
    assert 'UHLMNav-v0' in gym.registry


def test_info_leaves_the_episode_key_to_the_standard_wrappers():
    env = gym.wrappers.RecordEpisodeStatistics(gym.make('UHLMNav-v0', episode_timeout=2.0))
    env.reset(seed=0)
    for _ in range(4):
        _, _, _, truncated, info = env.step(0)
    assert truncated and info['episode']['l'] == 4 and info['episode_number'] == 0


@pytest.mark.parametrize('control', ['agent', 'hybrid'])
def test_the_probe_guess_changes_nothing(control):
    """step() keeps the probe's decision when the probe guessed the action, else the Agent
    decides anew: both paths give the same episode."""
    runs = []
    for speculate in (True, False):
        env = gym.make('UHLMNav-v0', control=control, max_angular=math.pi,
                       episode_timeout=40.0)
        env.unwrapped._speculate = speculate
        rng = np.random.default_rng(5)
        trace = []
        for e in range(3):
            obs, info = env.reset(seed=9) if e == 0 else env.reset()
            trace.append(obs)
            done = False
            while not done:
                a = int(rng.choice(4, p=[0.55, 0.2, 0.15, 0.1]))   # repeats often: many hits
                obs, reward, terminated, truncated, info = env.step(a)
                trace += [obs, reward, info['periods'], info['accepted']]
                done = terminated or truncated
        runs.append(trace)
    # > 150: a hit just after a leave or at a revisited hit point keeps the rule's side
    # without asking the learner, and the boundary rules hit less often
    assert len(runs[0]) == len(runs[1]) > 150
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_reward_is_the_sum_of_the_award_components():
    env = gym.make('UHLMNav-v0', control='hybrid')
    env.reset(seed=4)
    for a in [0, 1, 2, 3, 0, 0, 1] * 10:
        _, reward, terminated, truncated, info = env.step(a)
        assert sum(info['award']['components'].values()) == pytest.approx(reward, abs=1e-12)
        if terminated or truncated:
            break


@pytest.mark.parametrize('control', ['agent', 'hybrid'])
def test_award_components_equal_the_runner(control):
    """The award components (a cost per step, none for no move, goal and collision
    events): the rewards are the runner's awards and info carries the components' sums."""
    critic = dict(no_progress_award=-1.0, step_cost=0.05, goal_award=10.0,
                  collision_award=-5.0)
    controller = EVERYWHERE if control == 'agent' else {}
    actions = _actions(seed=8)
    config = RunConfig(world='cluttered', episodes=3, seed=1, sim=dict(episode_timeout=60.0),
                       controller=controller, critic=critic)
    rec, _ = run_headless(config, learner=Scripted(actions))
    env = gym.make('UHLMNav-v0', world='cluttered', control=control, episode_timeout=60.0,
                   **critic)
    played = _play(env, actions, 3, seed=1)
    sums = {}
    for e, (poses, rewards, infos) in enumerate(played):
        rows = _rows(rec, e)
        at = [i['steps'] for i in infos]
        for j, (a, b) in enumerate(zip(at[:-1], at[1:])):
            awards = [float(r['award']) for r in rows[a:b] if r['award'] != '']
            assert rewards[j] == pytest.approx(sum(awards), abs=1e-12)
        for info in infos:
            for name, v in info['award']['components'].items():
                sums[name] = sums.get(name, 0.0) + v
    for name, v in rec.award_components.items():
        assert sums[name] == pytest.approx(v, abs=1e-9), name
    assert sums['collision'] < 0 and sums['step_cost'] < 0 and sums['no_progress'] < 0
