"""The project's learners through the Gymnasium loop give the headless runner's episodes."""
import math

import gymnasium as gym
import pytest

from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import build_learner, run_learner

KEYS = ('outcome', 'steps', 'path_length', 'straight_line', 'collisions', 'turns',
        'awards_pos', 'awards_neg', 'clusters_created', 'clusters_total')


@pytest.mark.parametrize('learner,controller', [
    ('mlp_art_rl', {}), ('qlearning', {}), ('random', {}), ('rules', {}),
    ('mlp_art_rl_current_award', dict(epsilon=0.2))])
def test_adapter_equals_headless_runner(learner, controller):
    config = RunConfig(world='one_obstacle', episodes=3, seed=4, learner=learner,
                       controller=controller, sim=dict(episode_timeout=60.0))
    rec, head = run_headless(config)
    epsilon = controller.get('epsilon', 0.0)
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0)
    built = build_learner(learner, seed=4, **{k: v for k, v in controller.items()
                                              if k != 'epsilon'})
    rows, through_gym = run_learner(env, built, 3, seed=4, epsilon=epsilon)
    assert [[r[k] for k in KEYS] for r in rows] == \
        [[getattr(e, k) for k in KEYS] for e in rec.episodes]
    assert through_gym.n_clusters == head.n_clusters
    if learner == 'qlearning':
        assert through_gym.q_.tolist() == head.q_.tolist() and head.updates_ > 0


def test_adapter_learns_in_agent_control_too():
    """With control='agent' the learner decides every step (no rules): MLP-ART-RL creates
    clusters from the very first steps."""
    env = gym.make('UHLMNav-v0', episode_timeout=20.0)
    rows, learner = run_learner(env, build_learner('mlp_art_rl', seed=0), 2, seed=0)
    assert len(rows) == 2 and learner.n_clusters > 0
    assert all(r['steps'] == 40 or r['outcome'] == 'goal' for r in rows)
    assert all(math.isfinite(r['wall_time']) for r in rows)


def test_adapter_refuses_spaces_learners_cannot_read():
    env = gym.make('UHLMNav-v0', observation='scan')
    with pytest.raises(ValueError, match="observation='features'"):
        run_learner(env, build_learner('rules'), 1)
