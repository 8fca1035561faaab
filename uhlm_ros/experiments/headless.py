"""Episodes in-process, with no DDS: the same world, features, rules, award rule and learners as
the ROS graph, called in the same order as the lockstep graph calls them.

Per observation k (the sim node publishes scan and odom of step k; the critic judges step k-1;
the controller learns from that award, then decides step k):

1. ranges and pose pass through :mod:`uhlm_ros.navigation.wire` (float32 ranges, yaw through a
   quaternion), exactly what the nodes receive over DDS;
2. the :class:`~uhlm_ros.navigation.award.Critic` judges step k-1 from observation k;
   (:class:`~uhlm_ros.navigation.award.EventPairer` adds the goal and collision components
   of the events stamped k, fed before the observation as the sim publishes them);
3. the :class:`~uhlm_ros.navigation.agent.Agent` learns from that award, then decides step k;
4. the world steps with the command. At the terminal observation the episode's last award is
   still learned, no command is applied and the next episode starts.
"""
from dataclasses import dataclass, field
import time

from sim_node.world import load_world, World
# FrozenLearner is the learners' own (learners.wrappers); run_headless freezes with it, and the
# sweep's probe imports it from here.
from uhlm_ros.learners.wrappers import FrozenLearner
from uhlm_ros.navigation.agent import Agent
from uhlm_ros.navigation.award import Critic, EventPairer, target_visible
from uhlm_ros.navigation.wire import as_float32, through_odometry
from uhlm_ros.params import (agent_config, award_config, check_values, controller_params,
                             CRITIC_PARAMS, DEFAULT_LEARNER, make_learner)
from uhlm_ros.records import Decision, Learned
from uhlm_ros.runlog import RunRecorder

# World keyword arguments, named like the sim node's parameters.
SIM_KEYS = ('n_beams', 'range_max', 'range_min', 'noise_std', 'control_period', 'substeps',
            'max_linear', 'max_angular', 'episode_timeout', 'stop_on_collision')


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


def key_of(sim_time):
    """Stamp key (ns) of an observation at ``sim_time`` seconds."""
    return int(round(sim_time * 1e9))


def run_headless(config, learner=None, memory=None, recorder=None, progress=None,
                 freeze=False):
    """Run ``config.episodes`` episodes; return (recorder, learner).

    ``learner`` carries learning over from an earlier run (default: a fresh one); ``memory``
    the map memory an earlier run ended with (its ``recorder.memory``; default: an empty one).
    The memory is used and grown in place, and ``recorder.memory`` is the one this run ended
    with. ``freeze`` keeps both from learning; ``progress(episode_row)`` is called per episode.
    """
    spec = load_world(config.world)
    world = World(spec, seed=config.seed, **config.sim)
    values = config.controller_values()
    learner = learner if learner is not None else build_learner(config)
    acting = FrozenLearner(learner) if freeze else learner
    agent = Agent(acting, agent_config(values), seed=config.seed, memory=memory)
    critic_cfg = award_config(config.critic_values())
    critic = Critic(critic_cfg)
    pairer = EventPairer(critic_cfg)
    recorder = recorder if recorder is not None else RunRecorder()
    recorder.award_parameters = dict(config.critic_values())
    recorder.memory = agent.memory
    # LaserScan metadata travels as float32 too.
    angle_min, angle_inc, range_min, range_max = (float(v) for v in as_float32(
        [world.angle_min, world.angle_increment, world.range_min, world.range_max]))
    offset = 0                 # the sim node's gap of one extra period between episodes
    last_key = None
    period_ns = key_of(world.control_period)
    for _ in range(config.episodes):
        wall0 = time.perf_counter()
        world.reset()
        if last_key is not None:
            offset += max(0, last_key + 2 * period_ns - (key_of(world.time) + offset))
        critic.reset()
        collided = False
        while True:
            key = key_of(world.time) + offset
            pose = through_odometry(world.pose)
            ranges = as_float32(world.scan())
            goal = world.goal
            visible = target_visible(ranges, angle_min, angle_inc, pose, goal,
                                     critic_cfg.visible_margin)
            # The sim's order: /collision and the /episode end event, then the observation.
            if collided:
                pairer.event(key, 'collision')
            if world.done and world.outcome == 'goal':
                pairer.event(key, 'goal')
            award = critic.observe(key, pose, goal, visible)
            if award is not None:
                award = pairer.judged(key, award)
                recorder.award(award.key, award.value, award.components)
                learned = agent.apply_award(award.key, award.value)
                if learned is not None:
                    recorder.add_learned(Learned.from_step(learned, learner.n_clusters))
            # The controller answers every observation, the terminal one too (it cannot know
            # in-band that it is terminal); the sim discards that answer.
            clusters, vigilance = learner.n_clusters, learner.vigilance_
            d = agent.decide(key, ranges, angle_min, angle_inc, range_min, range_max, pose,
                             goal)
            record = Decision(key, d.mode, d.action, d.linear, d.angular, *pose, clusters,
                              vigilance)
            if world.done:
                recorder.add_decision(record.as_terminal(), world.episode, world.steps)
                last_key = key
                break
            recorder.add_decision(record, world.episode, world.steps)
            collided = world.step(d.linear, d.angular).collided
        # Once per episode, after its terminal observation: what the gap in the stamps makes the
        # controller node do at the next episode's first observation (forget the records no
        # award can reach, tell the learner: Q-learning completes its last update, the
        # actor-critics decay their exploration). Not before the first episode, as in the node.
        agent.end_episode()
        recorder.episode_end(world.episode, world.outcome, world.steps, world.episode_time,
                             world.path_length, world.collisions, goal,
                             wall_time=time.perf_counter() - wall0,
                             clusters_total=learner.n_clusters)
        if progress is not None:
            progress(recorder.episodes[-1])
    return recorder, learner
