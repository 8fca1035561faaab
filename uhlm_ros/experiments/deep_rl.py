"""Deep-RL baselines as study cells: Stable-Baselines3 DQN and PPO through ``UHLMNav-v0``.

A condition whose learner is one of :data:`ALGORITHMS` (``sb3_dqn``, ``sb3_ppo``) runs here
instead of the headless runner. It learns outside the Agent (a Gymnasium agent, not a
:class:`~uhlm_ros.learners.base.Learner`), on the environment that shares the headless
runner's control loop, and its cell has the headless cell's form:

* ``learn``: training episodes until ``budget`` environment steps (control periods, counted
  from the environment's episode rows as for every learner; the last episode runs to its end);
* ``frozen``: ``repeat`` greedy episodes (``predict(deterministic=True)``) from the new start
  positions of the headless frozen phase (world seed = seed + ``REPEAT_SEED_OFFSET``). There is
  no ``unfrozen`` phase.

The rule base of the condition chooses the control: ``rules: none`` is ``control='agent'`` (the
deep-RL agent decides every step), any other rule base ``control='hybrid'`` with it.
Hyperparameters are the rows of :data:`DQN_PARAMS` and :data:`PPO_PARAMS` (the condition's
``params``; any other key is an option of the environment). Stable-Baselines3 and torch are the
optional extra ``[sb3]``; :func:`available` says whether they import, and the study skips these
cells with one line when they do not. torch runs on one thread per cell (the sweep runs cells
in parallel processes).
"""

import math

from sim_node.params import defaults, Param
from uhlm_ros.params import check_values

ALGORITHMS = {'sb3_dqn': 'DQN', 'sb3_ppo': 'PPO'}
INSTALL_HINT = 'pip install .[sb3] (stable-baselines3 and CPU torch)'

_HIDDEN = Param('hidden', 64, 'Width of each of the two hidden layers of the policy (and Q) '
                'network.', min=1, max=4096)
# DQN: Stable-Baselines3's own defaults where they suit a budget of 10^4-10^5 steps; the
# replay ratio (gradient_steps / train_freq) is the row a tuned DQN turns up (Kielak 2020).
DQN_PARAMS = (
    Param('learning_rate', 1e-3, 'Adam step size.', min=1e-6, max=1.0),
    Param('buffer_size', 100000, 'Replay buffer (transitions).', min=100, max=10 ** 7),
    Param('learning_starts', 500, 'Steps of random actions before the first update.', min=0,
          max=10 ** 7),
    Param('batch_size', 64, 'Transitions per gradient step.', min=1, max=4096),
    Param('train_freq', 4, 'Environment steps between updates.', min=1, max=10 ** 5),
    Param('gradient_steps', 1, 'Gradient steps per update (the replay ratio is gradient_steps '
          '/ train_freq).', min=1, max=1000),
    Param('target_update_interval', 500, 'Environment steps between target-network copies.',
          min=1, max=10 ** 7),
    Param('exploration_fraction', 0.2, 'Fraction of the budget over which epsilon falls from '
          '1.', min=0.0, max=1.0),
    Param('exploration_final_eps', 0.05, 'Epsilon after the fall.', min=0.0, max=1.0),
    Param('gamma', 0.99, 'Discount.', min=0.0, max=1.0),
    _HIDDEN,
)
PPO_PARAMS = (
    Param('learning_rate', 3e-4, 'Adam step size.', min=1e-6, max=1.0),
    Param('n_steps', 512, 'Environment steps per rollout.', min=2, max=10 ** 6),
    Param('batch_size', 64, 'Minibatch size.', min=1, max=10 ** 6),
    Param('n_epochs', 10, 'Passes over each rollout.', min=1, max=1000),
    Param('gamma', 0.99, 'Discount.', min=0.0, max=1.0),
    Param('ent_coef', 0.01, 'Entropy bonus.', min=0.0, max=1.0),
    _HIDDEN,
)
TABLES = {'sb3_dqn': DQN_PARAMS, 'sb3_ppo': PPO_PARAMS}


def available():
    """True when Stable-Baselines3 (and so torch) imports."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        return False
    return True


def split_params(learner, params):
    """(hyperparameters with defaults filled in, environment options) of a condition's
    ``params``; ValueError names a bad hyperparameter."""
    table = TABLES[learner]
    names = {p.name for p in table}
    hyper = check_values(table, {k: v for k, v in params.items() if k in names})
    return hyper, {k: v for k, v in params.items() if k not in names}


def env_options(cond):
    """The ``UHLMNav-v0`` options of a condition: its control, rule base, critic and the
    environment options among its params."""
    _, options = split_params(cond.learner, cond.params)
    options = dict(options, **cond.critic)
    if cond.rules == 'none':
        options['control'] = 'agent'
    else:
        options.update(control='hybrid', rules=cond.rules)
    return options


def check_condition_params(cond):
    """ValueError for a bad hyperparameter or environment option of a deep-RL condition (the
    environment is built once: the options' own one-line refusals)."""
    split_params(cond.learner, cond.params)
    if cond.rules == 'bug2':
        raise ValueError("rules bug2 never asks a learner: nothing for %s to learn"
                         % cond.learner)


def _model(learner, env, hyper, seed):
    import stable_baselines3
    import torch
    torch.set_num_threads(1)
    hyper = dict(hyper)
    hidden = hyper.pop('hidden')
    cls = getattr(stable_baselines3, ALGORITHMS[learner])
    return cls('MlpPolicy', env, seed=seed, verbose=0, device='cpu',
               policy_kwargs=dict(net_arch=[hidden, hidden]), **hyper)


class _Budget:
    """Stable-Baselines3 callback (built lazily: BaseCallback needs the import) that stops
    training at the first episode end once the episodes took ``budget`` control periods."""

    @staticmethod
    def make(log, budget):
        from stable_baselines3.common.callbacks import BaseCallback

        class Budget(BaseCallback):
            def _on_step(self):
                return log.periods < budget or not log.just_ended
        return Budget()


def _episode_log():
    import gymnasium

    class EpisodeLog(gymnasium.Wrapper):
        """Keeps every ended episode's row (``info['episode_row']``) and the control periods
        of the ended episodes."""

        def __init__(self, env):
            super().__init__(env)
            self.rows = []
            self.periods = 0
            self.just_ended = False

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            self.just_ended = bool(terminated or truncated)
            if self.just_ended:
                row = dict(info['episode_row'], clusters_created=0, clusters_total=0)
                self.rows.append(row)
                self.periods += int(row['steps'])
            return obs, reward, terminated, truncated, info
    return EpisodeLog


def _phase(rows, phase):
    return dict(episodes=[dict(r, phase=phase) for r in rows])


def _greedy(model, world, options, seed, episodes):
    """Episode rows of ``episodes`` greedy episodes of ``model`` in ``world`` (reset with
    ``seed`` first): the learned policy, no more learning."""
    import gymnasium
    env = _episode_log()(gymnasium.make('UHLMNav-v0', world=world, **options))
    obs, _ = env.reset(seed=seed)
    while len(env.rows) < episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return env.rows


def run_phases(cond, world, seed, budget, repeat, held_out, repeat_seed, label=str):
    """Train ``cond`` (a deep-RL :class:`~uhlm_ros.experiments.registry.Condition`) in
    ``world`` for ``budget`` environment steps, then measure it greedy: the phases of its cell
    (see the module docstring). ``label(world)`` names a held-out world in its rows."""
    import gymnasium
    from sim_node.world import effective_episode_timeout
    import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
    if not available():
        raise RuntimeError('%s needs Stable-Baselines3: %s' % (cond.name, INSTALL_HINT))
    hyper, _ = split_params(cond.learner, cond.params)
    options = env_options(cond)
    log = _episode_log()(gymnasium.make('UHLMNav-v0', world=world, **options))
    model = _model(cond.learner, log, hyper, seed)
    # SB3 resets its environment with the model's seed first (the headless runner's first
    # episode of this seed), the later ones unseeded (its next episodes). Its schedules
    # (epsilon over exploration_fraction) run over total_timesteps: the budget plus one longest
    # episode, so the callback, which stops at the first episode end past the budget, always
    # ends training, and a schedule ends where the budget does.
    world_options = log.unwrapped.options
    # The timeout the World runs with (the option's 0 means the world file's, else 120 s).
    timeout = effective_episode_timeout(log.unwrapped.spec_world,
                                        world_options['episode_timeout'])
    longest = int(math.ceil(timeout / world_options['control_period']))
    model.learn(total_timesteps=budget + longest + 1, callback=_Budget.make(log, budget))
    phases = dict(learn=_phase(log.rows, 'learn'))
    if repeat:
        phases['frozen'] = dict(_phase(_greedy(model, world, options, repeat_seed, repeat),
                                       'frozen'), clusters_needed=0)
        held = []
        for other in held_out:
            held += [dict(row, eval_world=label(other))
                     for row in _greedy(model, other, options, repeat_seed, repeat)]
        if held_out:
            phases['held_out'] = _phase(held, 'held_out')
    return phases


def describe(learner):
    """One line: the algorithm and its hyperparameters' defaults."""
    return '%s (Stable-Baselines3), defaults %s' % (ALGORITHMS[learner], ', '.join(
        '%s=%s' % kv for kv in defaults(TABLES[learner]).items()))
