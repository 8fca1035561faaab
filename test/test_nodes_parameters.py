"""The controller's start-up values: earlier names as aliases, values it has no parameter for."""
import pytest
pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402,I100

from uhlm_ros.nodes.controller_node import (ControllerNode,  # noqa: E402
                                            unknown_parameter_warnings)

pytestmark = pytest.mark.ros


def test_another_learners_parameter_names_the_learners_that_take_it():
    lines = unknown_parameter_warnings(['hidden', 'no_such_thing'], 'rnn_rl')
    assert len(lines) == 2
    assert lines[0].startswith("parameter hidden is not one of learner rnn_rl's, ignored")
    assert 'uhlm' in lines[0] and 'mlp_art_rl' in lines[0] and 'rnn_rl,' not in lines[0]
    assert lines[1] == 'parameter no_such_thing is not a parameter of controller_node, ignored'


def test_the_controller_starts_with_an_alias_and_a_foreign_parameter(ros_context):
    ctx, executor = ros_context
    node = ControllerNode(context=ctx, parameter_overrides=[
        Parameter('follow_distance', value=0.9), Parameter('map_memory', value=True),
        Parameter('hidden', value=[0])])
    try:
        assert node.values['learner'] == 'rnn_rl'
        assert node.values['boundary.follow_distance'] == 0.9
        assert node.agent.config.boundary.follow_distance == 0.9
        assert node.values['map.memory'] is True and node.agent.config.map.memory
        assert not node.has_parameter('follow_distance') and not node.has_parameter('hidden')
    finally:
        node.destroy_node()


def test_an_alias_and_its_new_name_together_are_refused(ros_context):
    ctx, _ = ros_context
    with pytest.raises(ValueError, match='given twice'):
        ControllerNode(context=ctx, parameter_overrides=[
            Parameter('follow_distance', value=0.9),
            Parameter('boundary.follow_distance', value=0.8)])


def test_a_bad_value_under_an_alias_is_refused_under_the_new_name(ros_context):
    ctx, _ = ros_context
    with pytest.raises(ValueError, match='boundary.follow_distance'):
        ControllerNode(context=ctx, parameter_overrides=[
            Parameter('follow_distance', value=-5.0)])


def test_a_learner_that_learns_nothing_saves_and_resumes_the_map_memory(ros_context, tmp_path):
    """The map memory is the run's state whatever the learner: with ``rules`` and map.memory on,
    the controller's file holds the memory beside the (empty) learner and a restart resumes
    it."""
    import numpy as np
    ctx, _ = ros_context
    path = str(tmp_path / 'model.npz')
    params = [Parameter('learner', value='rules'), Parameter('map.memory', value=True),
              Parameter('model_file', value=path)]
    node = ControllerNode(context=ctx, parameter_overrides=params)
    try:
        node.agent.memory.learn(np.array([[1.0, 2.0], [4.0, 4.0]]))
        ok, message = node.save_model()
        assert ok, message
    finally:
        node.destroy_node()
    again = ControllerNode(context=ctx, parameter_overrides=params)
    try:
        assert again.agent.memory.n_points_ == 2
        np.testing.assert_allclose(again.agent.memory_points(), [[1.0, 2.0], [4.0, 4.0]])
    finally:
        again.destroy_node()
    node = ControllerNode(context=ctx, parameter_overrides=[Parameter('learner', value='rules')])
    try:
        assert node.save_model()[0] is False       # no file, memory off: nothing to save
    finally:
        node.destroy_node()
