"""Gymnasium environment ``UHLMNav-v0`` over the project's world, features, actions and critic.

``import uhlm_ros.gym`` registers it, so ``gymnasium.make('UHLMNav-v0', world='u_trap')`` works
without reinstalling; ``gymnasium.make('uhlm_ros.gym:UHLMNav-v0')`` imports and registers in one
go. Pure: no rclpy. See ``docs/gym.md``.
"""
import gymnasium

from uhlm_ros.gym.env import ENV_ID, OptionError, OPTIONS, UHLMNavEnv

__all__ = ['ENV_ID', 'OptionError', 'OPTIONS', 'UHLMNavEnv', 'register_envs']


def register_envs():
    """Register ``UHLMNav-v0`` with Gymnasium (once; the ``gymnasium.envs`` entry point)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point='uhlm_ros.gym.env:UHLMNavEnv',
                           nondeterministic=False)


register_envs()
