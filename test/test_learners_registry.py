"""The learner registry: built-ins, parameters, files, and a learner defined here is usable by
the headless runner and by an in-process controller node without touching any other file."""
import numpy as np
import pytest

from uhlm_ros import learners
from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.learners.base import Learner, N_OUTPUTS, ParamDoc, StepInfo
from uhlm_ros.params import controller_params, learner_params, RUNTIME_PARAMS


@learners.register('test_left_counter', 'test: always LEFT, counts what it learns')
class LeftCounter(Learner):
    """Always LEFT (action 1); counts learn() calls and the awards of rule steps."""

    PARAMS = {'bonus': ParamDoc('A test parameter.', min=0.0, max=10.0)}
    calls = []

    def __init__(self, bonus=1.5, seed=None):
        self.bonus = bonus
        self.seed = seed
        self._init_state()

    def _init_state(self):
        self.learned_ = 0
        self.rule_awards_ = 0

    def predict(self, x):
        y = np.zeros(N_OUTPUTS)
        y[1] = self.bonus
        return y

    def learn(self, x, award, y=None):
        self.learned_ += 1
        return StepInfo(branch='counted', action=int(np.argmax(y)))

    def award_only(self, award):
        self.rule_awards_ += 1

    def _get_state(self):
        return {'learned': np.array(self.learned_)}

    def _set_state(self, state):
        self.learned_ = int(state['learned'])


def test_builtins_are_registered_with_documented_parameters():
    names = learners.names()
    for name in ('uhlm', 'mlp_art_rl', 'mlp_rl', 'mlp', 'rnn_rl', 'td_falcon', 'qlearning',
                 'rules', 'random', 'test_left_counter'):
        assert name in names
    for name in names:
        table = learner_params(name)      # every parameter has a ParamDoc; none clashes
        runtime = {p.name for p in RUNTIME_PARAMS}
        assert not runtime & {p.name for p in table}
        for p in table:
            assert p.check(p.default) == '', (name, p.name)
    with pytest.raises(ValueError, match='learner must be one of'):
        learners.get('no_such_learner')
    with pytest.raises(ValueError, match='takes no parameter'):
        learners.make('uhlm', no_such=1)


def test_register_refuses_a_second_class_under_one_name():
    with pytest.raises(ValueError, match='already registered'):
        @learners.register('uhlm')
        class Other(Learner):
            def __init__(self):
                pass
    with pytest.raises(TypeError):
        learners.register('not_a_learner')(int)


def test_get_set_params_sklearn_style():
    u = learners.make('uhlm', seed=3, gamma=0.5)
    p = u.get_params()
    assert p['gamma'] == 0.5 and p['seed'] == 3 and p['hidden'] == (10,)
    u.set_params(gamma=0.8)
    assert u.get_params()['gamma'] == 0.8
    with pytest.raises(ValueError):
        u.set_params(gamma=2.0)
    assert u.get_params()['gamma'] == 0.8          # a refused change leaves the old value
    with pytest.raises(ValueError, match='takes no parameter'):
        u.set_params(nope=1)


def test_a_learner_defined_in_a_test_module_runs_headless(tmp_path):
    rec, learner = run_headless(RunConfig(world='one_obstacle', episodes=1, seed=0,
                                          learner='test_left_counter',
                                          controller={'bonus': 2.0}))
    assert isinstance(learner, LeftCounter) and learner.bonus == 2.0
    model_actions = [r['action'] for r in rec.steps.values() if r['mode'] == 'model']
    assert model_actions and set(model_actions) == {1}
    assert 0 < learner.learned_ <= len(model_actions)
    assert learner.rule_awards_ > 0                  # rule steps' awards reach award_only
    path = str(tmp_path / 'c.npz')
    learner.save(path)
    again = learners.load(path)
    assert isinstance(again, LeftCounter) and again.learned_ == learner.learned_
    assert again.bonus == 2.0
    assert 'bonus' in {p.name for p in controller_params('test_left_counter')}


@pytest.mark.ros
def test_a_learner_defined_in_a_test_module_runs_in_the_controller_node(ros_context):
    from rclpy.parameter import Parameter
    from uhlm_ros.nodes.controller_node import ControllerNode
    ctx, executor = ros_context
    node = ControllerNode(context=ctx, parameter_overrides=[
        Parameter('learner', value='test_left_counter'), Parameter('bonus', value=3.0)])
    executor.add_node(node)
    assert isinstance(node.learner, LeftCounter) and node.learner.bonus == 3.0
    assert node.get_parameter('bonus').value == 3.0
    # another learner's parameters are not declared
    assert not node.has_parameter('vigilance')


def test_corrupt_and_foreign_files_are_refused_naming_the_file(tmp_path):
    bad = tmp_path / 'bad.npz'
    bad.write_bytes(b'not a zip at all')
    with pytest.raises(ValueError, match='bad.npz'):
        learners.load(str(bad))
    foreign = tmp_path / 'foreign.npz'
    np.savez(str(foreign), a=np.zeros(3))
    with pytest.raises(ValueError, match='foreign.npz'):
        learners.load(str(foreign))
    with pytest.raises(ValueError, match='missing.npz'):
        learners.load(str(tmp_path / 'missing.npz'))
