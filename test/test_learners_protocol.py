"""The learner protocol: every caller uses only the interface of learners.base.Learner, a
learner that defines nothing but predict and learn runs everywhere (headless, through the gym,
in the controller node), and the wrappers handle every part of the interface."""
import math
import os
import re

import gymnasium as gym
import numpy as np
import pytest

from uhlm_ros import learners
from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import run_learner
from uhlm_ros.learners.base import Learner
from uhlm_ros.learners.wrappers import FrozenLearner, LearnerWrapper

ROOT = os.path.join(os.path.dirname(__file__), '..')
# Every public part of the interface, as the base class defines it.
PROTOCOL = sorted(n for n in vars(Learner) if not n.startswith('_'))
KEYS = ('outcome', 'steps', 'path_length', 'collisions', 'turns', 'awards_pos', 'awards_neg')


@learners.register('test_minimal', 'test: defines predict and learn, nothing else')
class Minimal(Learner):
    """Prefers KEEP a little; counts what it is asked and taught."""

    def __init__(self):
        self.asked_ = self.taught_ = 0

    def predict(self, x):
        self.asked_ += 1
        return np.array([0.6, 0.5, 0.5, 0.1])

    def learn(self, x, award, y=None):
        self.taught_ += 1


@pytest.fixture(scope='module', autouse=True)
def _registered():
    yield
    learners.unregister('test_minimal')


# ------------------------------------------------------------------ a minimal learner
@pytest.mark.parametrize('rules', ['simple', 'boundary', 'map'])
def test_a_minimal_learner_runs_headless(rules):
    rec, lr = run_headless(RunConfig(world='one_obstacle', episodes=2, seed=0,
                                     learner='test_minimal', controller={'rules': rules}))
    assert isinstance(lr, Minimal) and len(rec.episodes) == 2
    model = [r for r in rec.steps.values() if r['mode'] == 'model']
    assert model and lr.asked_ >= len(model) and 0 < lr.taught_ <= len(model)


def test_a_minimal_learner_runs_through_the_gym_as_headless():
    config = RunConfig(world='one_obstacle', episodes=2, seed=1, learner='test_minimal',
                       sim=dict(episode_timeout=60.0))
    rec, head = run_headless(config)
    env = gym.make('UHLMNav-v0', control='hybrid', episode_timeout=60.0)
    try:
        rows, through_gym = run_learner(env, Minimal(), 2, seed=1)
    finally:
        env.close()
    assert [[r[k] for k in KEYS] for r in rows] == \
        [[getattr(e, k) for k in KEYS] for e in rec.episodes]
    assert (through_gym.asked_, through_gym.taught_) == (head.asked_, head.taught_)
    assert head.taught_ > 0


@pytest.mark.ros
def test_a_minimal_learner_runs_in_the_controller_node(ros_context, spin):
    from test_nodes_learning import make, observe_steps
    from uhlm_ros.nodes.controller_node import ControllerNode
    executor, sim, ctrl = make(ros_context, ControllerNode, learner='test_minimal',
                               rules='simple', award_timeout=0.0)
    assert isinstance(ctrl.learner, Minimal)
    observe_steps(executor, sim, ctrl, spin, 3, award=1)
    assert spin(executor, lambda: len(sim.records('uhlm/learned')) == 3)
    assert [r['mode'] for r in sim.records('uhlm/decision')] == ['model'] * 3
    assert ctrl.learner.asked_ == 3 and ctrl.learner.taught_ == 3
    assert ctrl.save_model()[0] is False        # no model_file: nothing saved, no error


# ------------------------------------------------------------------ the wrappers
@pytest.mark.parametrize('cls', [LearnerWrapper, FrozenLearner])
def test_each_wrapper_overrides_or_deliberately_inherits_every_part(cls):
    """Adding a part to Learner without deciding, in each wrapper, whether it is forwarded,
    changed or taken as it is fails here."""
    assert 'INHERITS' in vars(cls), '%s names what it inherits on purpose' % cls.__name__
    own, inherits = set(vars(cls)), set(cls.INHERITS)
    missing = [n for n in PROTOCOL if n not in own and n not in inherits]
    assert not missing, '%s neither overrides nor inherits on purpose: %s' % (
        cls.__name__, ', '.join(missing))
    assert not own & inherits, 'both overridden and inherited: %s' % (own & inherits)
    assert inherits <= set(PROTOCOL), 'not parts of the protocol: %s' % (inherits - set(PROTOCOL))


# What each part is called with when a test goes through a wrapper (a part added to the
# protocol needs a row here too).
CALLS = {
    'award_only': (1.0,), 'end_episode': (), 'get_params': (False,),
    'needs_new_cluster': (np.zeros(15), 1, np.zeros(4)),
    'learn': (np.zeros(15), 1, np.zeros(4)), 'note_decision': ('hit', 1),
    'note_place': ((0.0, 0.0, 0.0), (1.0, 0.0)), 'predict': (np.zeros(15),), 'reset': (),
    'save': ('file.npz', {'map_memory.centers': np.zeros((1, 2))}), 'set_params': (),
}
ATTRIBUTES = ('explore', 'frozen', 'label', 'learns', 'n_clusters', 'name', 'unwrapped',
              'vigilance_', 'wants_rule_awards')


def _spy():
    """A learner whose every part records that it was reached and answers with its name."""
    heard = []

    def method(part):
        def call(self, *args, **kwargs):
            heard.append((part, args))
            return part
        return call

    def value(part):
        def get(self):
            heard.append((part, ()))
            return part
        return property(get)
    body = {p: method(p) for p in CALLS}
    body.update({p: value(p) for p in ATTRIBUTES})
    return type('Spy', (Learner,), body)(), heard


def test_the_call_table_covers_the_protocol():
    forwarded = set(PROTOCOL) - set(LearnerWrapper.INHERITS)
    assert forwarded == set(CALLS) | set(ATTRIBUTES)


def _reach(wrapper, part):
    if part in CALLS:
        return getattr(wrapper, part)(*CALLS[part])
    return getattr(wrapper, part)


@pytest.mark.parametrize('part', sorted(set(CALLS) | set(ATTRIBUTES)))
def test_the_wrapper_forwards_each_part_to_inner(part):
    spy, heard = _spy()
    got = _reach(LearnerWrapper(spy), part)
    assert [h[0] for h in heard] == [part]
    assert heard[0][1] == CALLS.get(part, ())
    if part == 'set_params':
        assert isinstance(got, LearnerWrapper)          # set_params returns the wrapper
    elif part in ATTRIBUTES or part in ('get_params', 'learn', 'predict'):
        assert got == part                              # the inner's answer comes back


@pytest.mark.parametrize('part', sorted(set(FrozenLearner.INHERITS) - set(
    LearnerWrapper.INHERITS)))
def test_the_frozen_learner_forwards_what_freezing_leaves_alone(part):
    spy, heard = _spy()
    _reach(FrozenLearner(spy), part)
    assert [h[0] for h in heard] == [part]


def test_the_frozen_learner_changes_only_what_freezing_changes():
    spy, heard = _spy()
    frozen = FrozenLearner(spy)
    assert frozen.learns is False and frozen.wants_rule_awards is False
    assert frozen.frozen is True
    assert frozen.learn(np.zeros(15), 1, np.zeros(4)) is None
    frozen.award_only(1.0)
    frozen.end_episode()                   # the spy 'learns' (a truthy value): not told
    assert heard == [('learns', ())]
    rules = learners.make('rules')
    told = []
    rules.end_episode = lambda: told.append(True)
    FrozenLearner(rules).end_episode()     # a learner that learns nothing keeps episode state
    assert told == [True]


# ------------------------------------------------------------------ no probes
CALLERS = ('uhlm_ros/navigation/agent.py', 'uhlm_ros/gym/adapter.py', 'uhlm_ros/gym/env.py',
           'uhlm_ros/nodes/controller_node.py', 'uhlm_ros/experiments/headless.py',
           'uhlm_ros/learners/wrappers.py')


@pytest.mark.parametrize('path', CALLERS)
def test_callers_call_the_interface_and_never_probe_a_learner(path):
    with open(os.path.join(ROOT, path)) as f:
        text = f.read()
    probes = re.findall(r'(?:getattr|hasattr)\((?:self\.)?_?(?:learner|inner|acting)\b[^)]*\)',
                        text)
    assert not probes, '%s probes a learner: %s' % (path, probes)


def test_the_base_defaults_are_documented_no_ops():
    lr = Learner()
    for part in PROTOCOL:
        member = vars(Learner)[part]
        if callable(member) or isinstance(member, (property, classmethod)):
            assert (member.__func__ if isinstance(member, classmethod) else
                    getattr(member, 'fget', member)).__doc__, '%s has no docstring' % part
    assert lr.predict(np.zeros(15)) is None and lr.learn(np.zeros(15), 1) is None
    assert lr.note_decision('hit', 1) is None and lr.note_place((0, 0, 0), (1, 0)) is None
    assert lr.award_only(1.0) is None and lr.end_episode() is None
    assert lr.wants_rule_awards is False
    assert lr.frozen is False and lr.unwrapped is lr
    assert FrozenLearner(LearnerWrapper(lr)).unwrapped is lr
    assert lr.n_clusters == 0 and math.isnan(lr.vigilance_)
