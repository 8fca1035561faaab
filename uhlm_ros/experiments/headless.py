"""Episodes in-process, with no DDS: the same world, features, rules, award rule and learners as
the ROS graph, called in the same order as the lockstep graph calls them.

Each observation runs one :meth:`~uhlm_ros.navigation.loop.ControlLoop.run_step` (observe,
judge step k-1, learn from that award, decide step k, step the world: the order and the
stamps live in :mod:`uhlm_ros.navigation.loop`, which the Gymnasium environment shares); the
runner writes what each step did to its :class:`~uhlm_ros.runlog.RunRecorder`. At the terminal
observation the episode's last award is still learned, no command is applied and the next
episode starts.
"""
from dataclasses import dataclass, field
import time

from sim_node.params import WORLD_KEYS
from sim_node.world import load_world, World
# FrozenLearner is the learners' own (learners.wrappers); run_headless freezes with it, and the
# sweep's probe imports it from here.
from uhlm_ros.learners.wrappers import FrozenLearner
from uhlm_ros.navigation.agent import Agent
from uhlm_ros.navigation.loop import ControlLoop
from uhlm_ros.params import (agent_config, award_config, check_values, controller_params,
                             CRITIC_PARAMS, DEFAULT_LEARNER, make_learner)
from uhlm_ros.records import Decision, Learned
from uhlm_ros.runlog import RunRecorder

# World keyword arguments, named as the sim node's parameters (sim_node.params.SimConfig).
SIM_KEYS = WORLD_KEYS


@dataclass
class RunConfig:
    """One run: a world, a learner, a seed and parameter overrides per node (by ROS name)."""

    world: str = 'one_obstacle'
    episodes: int = 5
    seed: int = 0
    learner: str = DEFAULT_LEARNER
    sim: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    critic: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.episodes < 1:
            raise ValueError('episodes must be >= 1')
        unknown = set(self.sim) - set(SIM_KEYS)
        if unknown:
            raise ValueError('unknown sim parameter(s): %s' % ', '.join(sorted(unknown)))

    def controller_values(self):
        """Every controller parameter, defaults overridden by this run's choices."""
        values = dict(self.controller, learner=self.learner, seed=self.seed)
        # The controller's turn timing must match the sim's control period and limits.
        if 'control_period' in self.sim:
            values.setdefault('control_period', float(self.sim['control_period']))
        if 'max_angular' in self.sim:
            values.setdefault('max_angular', float(self.sim['max_angular']))
        return check_values(controller_params(values['learner']), values)

    def critic_values(self):
        return check_values(CRITIC_PARAMS, self.critic)


def build_learner(config):
    """The learner a controller node with this run's parameters would build."""
    return make_learner(config.controller_values())


def run_headless(config, learner=None, memory=None, recorder=None, progress=None,
                 freeze=False, max_steps=None, bag=None):
    """Run ``config.episodes`` episodes; return (recorder, learner).

    ``max_steps``: a budget of environment steps (control periods, summed over episodes): no
    episode starts once the episodes so far took that many; the last one runs to its end.

    ``learner`` carries learning over from an earlier run (default: a fresh one); ``memory``
    the map memory an earlier run ended with (its ``recorder.memory``; default: an empty one).
    The memory is used and grown in place, and ``recorder.memory`` is the one this run ended
    with. ``freeze`` keeps both from learning; ``progress(episode_row)`` is called per episode.
    ``bag``: a path to write the run's messages to, as uhlm-graph's ``run.mcap``
    (:mod:`.headless_bag`).
    """
    spec = load_world(config.world)
    world = World(spec, seed=config.seed, **config.sim)
    values = config.controller_values()
    learner = learner if learner is not None else build_learner(config)
    acting = FrozenLearner(learner) if freeze else learner
    agent = Agent(acting, agent_config(values), seed=config.seed, memory=memory)
    loop = ControlLoop(world, agent, award_config(config.critic_values()))
    recorder = recorder if recorder is not None else RunRecorder()
    recorder.award_parameters = dict(config.critic_values())
    recorder.memory = agent.memory
    if bag is not None:
        from uhlm_ros.experiments.headless_bag import HeadlessBag
        bag = HeadlessBag(bag, world)
    try:
        _episodes(config, world, loop, learner, recorder, progress, max_steps, bag)
    finally:
        if bag is not None:
            bag.close()
    return recorder, learner


def _episodes(config, world, loop, learner, recorder, progress, max_steps, bag):
    steps = 0
    for _ in range(config.episodes):
        if max_steps is not None and steps >= max_steps:
            break
        wall0 = time.perf_counter()
        loop.begin_episode()
        while True:
            if bag is not None:
                bag.before_step()
            step = loop.run_step()
            if bag is not None:
                bag.step(step, loop.scan_meta, world.control_period)
            obs, award, d = step.observation, step.observation.award, step.decision
            if award is not None:
                recorder.award(award.key, award.value, award.components)
                if step.learned is not None:
                    recorder.add_learned(Learned.from_step(step.learned, step.clusters))
            record = Decision(obs.key, d.mode, d.action, d.linear, d.angular, *obs.pose,
                              step.clusters, step.vigilance)
            # the terminal observation's answer is recorded as such: the sim discards it
            recorder.add_decision(record.as_terminal() if obs.done else record, obs.episode,
                                  obs.step)
            if obs.done:
                break
        # Once per episode, after its terminal observation (not before the first episode, as
        # in the node): Q-learning completes its last update, the actor-critics decay their
        # exploration.
        loop.end_episode()
        recorder.episode_end(world.episode, world.outcome, world.steps, world.episode_time,
                             world.path_length, world.collisions, obs.goal,
                             wall_time=time.perf_counter() - wall0,
                             clusters_total=learner.n_clusters)
        steps += world.steps
        if progress is not None:
            progress(recorder.episodes[-1])
