"""UHLMNav-v0 in Gymnasium's SyncVectorEnv and AsyncVectorEnv: the same numbers as single
environments with the same seeds."""
import gymnasium as gym
import numpy as np
import pytest

import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)

SEEDS = [3, 4]
ACTIONS = [[0, 1], [2, 0], [1, 3], [0, 0], [3, 2], [0, 1]]


def _single(seed):
    env = gym.make('UHLMNav-v0', control='hybrid')
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for pair in ACTIONS:
        obs, reward, terminated, truncated, _ = env.step(pair[SEEDS.index(seed)])
        assert not (terminated or truncated)
        out.append(obs)
        rewards.append(reward)
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize('kind', ['sync', 'async'])
def test_vector_of_two_equals_two_single_environments(kind):
    fns = [lambda: gym.make('UHLMNav-v0', control='hybrid')] * 2
    vec = gym.vector.SyncVectorEnv(fns) if kind == 'sync' else gym.vector.AsyncVectorEnv(fns)
    try:
        obs, info = vec.reset(seed=SEEDS)
        assert obs.shape == (2, 15)
        assert info['pose'].shape == (2, 3) and list(info['episode_number']) == [0, 0]
        seen, rewards = [obs], []
        for pair in ACTIONS:
            obs, reward, terminated, truncated, info = vec.step(np.array(pair))
            seen.append(obs)
            rewards.append(reward)
            assert not terminated.any() and not truncated.any()
            assert info['award']['value'].tolist() == reward.tolist()
        seen, rewards = np.array(seen), np.array(rewards)
    finally:
        vec.close()
    for i, seed in enumerate(SEEDS):
        obs_1, rewards_1 = _single(seed)
        assert np.array_equal(seen[:, i], obs_1)
        assert np.array_equal(rewards[:, i], rewards_1)
    assert not np.array_equal(seen[:, 0], seen[:, 1])


def test_vector_autoreset_starts_the_next_episode():
    vec = gym.vector.SyncVectorEnv([lambda: gym.make('UHLMNav-v0', episode_timeout=1.0)] * 2)
    try:
        vec.reset(seed=[0, 1])
        for _ in range(2):
            _, _, _, truncated, info = vec.step(np.array([0, 0]))
        assert truncated.all() and list(info['outcome']) == ['timeout', 'timeout']
        vec.step(np.array([0, 0]))                     # next-step autoreset
        _, _, _, _, info = vec.step(np.array([0, 0]))
        assert list(info['episode_number']) == [1, 1]
    finally:
        vec.close()
