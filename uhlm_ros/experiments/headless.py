"""Episodes in-process, with no DDS: the same world, features, rules, award rule and learners as
the ROS graph, called in the same order as the lockstep graph calls them.

Each observation runs one :meth:`~uhlm_ros.navigation.loop.ControlLoop.run_step` (observe,
judge step k-1, learn from that award, decide step k, step the world: the order and the
stamps live in :mod:`uhlm_ros.navigation.loop`, which the Gymnasium environment shares); the
runner writes what each step did to its :class:`~uhlm_ros.runlog.RunRecorder`. At the terminal
observation the episode's last award is still learned, no command is applied and the next
episode starts.

Several robots (a world file's ``robots:`` list): :func:`run_fleet` runs one learner, one
:class:`~uhlm_ros.navigation.agent.Agent` (with its own map memory) and one ControlLoop per
robot, each loop fed by its :class:`sim_node.world.Robot`, with the same code as one robot. Per
control period, as the lockstep graph does it: every robot still running observes (its award
of step k-1 judged), learns and decides, in the world file's order; then ``World.step_all``
steps all of them at once. A robot whose observation is terminal answers it (recorded as
terminal, as with one robot) and then waits, observing nothing, until every robot has ended
the episode. Robot i's learner and agent are seeded ``seed + i`` (the world keeps ``seed``), so
two robots do not make the same random choices; robot 0's are those of a one-robot run.
:func:`run_headless` is the one-robot case of :func:`run_fleet`.
"""
from dataclasses import dataclass, field, replace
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
    """Run ``config.episodes`` episodes of a one-robot world; return (recorder, learner).

    ``max_steps``: a budget of environment steps (control periods, summed over episodes): no
    episode starts once the episodes so far took that many; the last one runs to its end.

    ``learner`` carries learning over from an earlier run (default: a fresh one); ``memory``
    the map memory an earlier run ended with (its ``recorder.memory``; default: an empty one).
    The memory is used and grown in place, and ``recorder.memory`` is the one this run ended
    with. ``freeze`` keeps both from learning; ``progress(episode_row)`` is called per episode.
    ``bag``: a path to write the run's messages to, as uhlm-graph's ``run.mcap``
    (:mod:`.headless_bag`). A world of several robots is refused: :func:`run_fleet` runs it.
    """
    ((_, recorder, learner),) = run_fleet(
        config, learners=[learner], memories=[memory], recorders=[recorder],
        progress=None if progress is None else (lambda _name, row: progress(row)),
        freeze=freeze, max_steps=max_steps, robots=1, bag=bag)
    return recorder, learner


def run_fleet(config, learners=None, memories=None, recorders=None, progress=None,
              freeze=False, max_steps=None, robots=None, bag=None):
    """Run ``config.episodes`` shared episodes of every robot of ``config.world``; return one
    (name, recorder, learner) per robot in the world file's order (name '' for a one-robot
    world). See the module docstring for the order of a step and the seeds.

    ``learners``, ``memories``, ``recorders``: one per robot (None, or None in a place: a
    fresh one), as :func:`run_headless`'s ``learner``, ``memory`` and ``recorder``; each
    recorder's ``memory`` is its robot's map memory at the end. ``max_steps``: as in
    run_headless, counting the world's control periods (an episode's are those of its
    longest-running robot). ``progress(name, episode_row)`` is called per robot and episode.
    ``robots``: the number of robots the caller expects (ValueError for another). ``bag``: as
    in run_headless, a one-robot world only (simplified: the bag writer knows one robot's
    topics).
    """
    spec = load_world(config.world)
    world = World(spec, seed=config.seed, **config.sim)
    n = len(world.robots)
    if robots is not None and n != robots:
        raise ValueError('world %s has %d robots, expected %d%s'
                         % (spec.name, n, robots,
                            ': run it with run_fleet' if robots == 1 else ''))
    if bag is not None and n > 1:
        raise ValueError('a bag of a headless run takes one robot; world %s has %d'
                         % (spec.name, n))
    learners = _per_robot('learners', learners, n)
    memories = _per_robot('memories', memories, n)
    recorders = _per_robot('recorders', recorders, n)
    critic_values = config.critic_values()
    award = award_config(critic_values)
    loops = []
    for i, robot in enumerate(world.robots):
        own = replace(config, seed=config.seed + i) if i else config
        if learners[i] is None:
            learners[i] = build_learner(own)
        acting = FrozenLearner(learners[i]) if freeze else learners[i]
        agent = Agent(acting, agent_config(own.controller_values()), seed=own.seed,
                      memory=memories[i])
        # One robot: the loop drives the World itself; several: each its Robot.
        loops.append(ControlLoop(world if n == 1 else robot, agent, award))
        if recorders[i] is None:
            recorders[i] = RunRecorder()
        recorders[i].award_parameters = dict(critic_values)
        recorders[i].memory = agent.memory
    if bag is not None:
        from uhlm_ros.experiments.headless_bag import HeadlessBag
        bag = HeadlessBag(bag, world)
    try:
        _episodes(config, world, loops, learners, recorders, progress, max_steps, bag)
    finally:
        if bag is not None:
            bag.close()
    return [(robot.name, recorders[i], learners[i]) for i, robot in enumerate(world.robots)]


def _episodes(config, world, loops, learners, recorders, progress, max_steps, bag):
    n = len(loops)
    steps = 0
    for _ in range(config.episodes):
        if max_steps is not None and steps >= max_steps:
            break
        wall0 = time.perf_counter()
        world.reset()
        # the sim's gap in the stamps follows the last observation of any robot
        last = max((loop.last_key for loop in loops if loop.last_key is not None),
                   default=None)
        for loop in loops:
            loop.begin_episode(reset=False, last_key=last)
        answered = [False] * n      # the robot answered its terminal observation: it waits
        goals = [None] * n
        while True:
            commands = [(0.0, 0.0)] * n
            for i, loop in enumerate(loops):
                if answered[i]:
                    continue
                if bag is not None:
                    bag.before_step()
                step = loop.run_step(act=False)
                if bag is not None:
                    bag.step(step, loop.scan_meta, world.control_period)
                _record(recorders[i], step)
                goals[i] = step.observation.goal
                if step.observation.done:
                    answered[i] = True
                else:
                    commands[i] = (step.decision.linear, step.decision.angular)
            if all(answered):
                break
            for loop, result in zip(loops, world.step_all(commands)):
                if result is not None:
                    loop.stepped(result)
        wall = time.perf_counter() - wall0
        # Once per episode, after its terminal observation (not before the first episode, as
        # in the node): Q-learning completes its last update, the actor-critics decay their
        # exploration.
        for loop in loops:
            loop.end_episode()
        for i, robot in enumerate(world.robots):
            recorders[i].episode_end(robot.episode, robot.outcome, robot.steps,
                                     robot.episode_time, robot.path_length, robot.collisions,
                                     goals[i], wall_time=wall,
                                     clusters_total=learners[i].n_clusters)
            if progress is not None:
                progress(robot.name, recorders[i].episodes[-1])
        steps += max(robot.steps for robot in world.robots)


def _per_robot(what, values, n):
    """A list of n entries from ``values`` (None: n Nones)."""
    if values is None:
        return [None] * n
    values = list(values)
    if len(values) != n:
        raise ValueError('%s: one per robot (%d), got %d' % (what, n, len(values)))
    return values


def _record(recorder, step):
    """What one run of the loop did, into the robot's recorder."""
    obs, award, d = step.observation, step.observation.award, step.decision
    if award is not None:
        recorder.award(award.key, award.value, award.components)
        if step.learned is not None:
            recorder.add_learned(Learned.from_step(step.learned, step.clusters))
    record = Decision(obs.key, d.mode, d.action, d.linear, d.angular, *obs.pose,
                      step.clusters, step.vigilance)
    # the terminal observation's answer is recorded as such: the sim discards it
    recorder.add_decision(record.as_terminal() if obs.done else record, obs.episode, obs.step)
