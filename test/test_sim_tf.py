"""tf on the wire (sim_node/tf_wire.py): without tf2_msgs (this project's wheels) the sim says so
in one INFO line and publishes nothing on tf; with it, one TFMessage per observation, the
odometry's pose, stamp and frames.

The present branch is exercised with a stand-in tf2_msgs module and a recording node (a real
publisher needs the real type support, which no wheel here has): it checks what the sim hands
the publisher, not the wire. On a real ROS 2 Jazzy install the in-process test below runs the
real branch (it then expects messages on /tf)."""
import importlib.util
import sys
import types

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.parameter import Parameter

from sim_node import tf_wire
from sim_node.node import SimNode

HAVE_TF2 = importlib.util.find_spec('tf2_msgs') is not None


class Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(text)


class RecordingNode:
    """What tf_publisher uses of a node: get_logger, create_publisher."""

    def __init__(self):
        self.logger, self.publishers, self.sent = Logger(), [], []

    def get_logger(self):
        return self.logger

    def create_publisher(self, msg_type, topic, qos, **kwargs):
        self.publishers.append((msg_type, topic, qos, kwargs))
        return types.SimpleNamespace(publish=self.sent.append)


def _odom():
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 125
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = 1.25, -3.5, 0.0
    p.orientation.z, p.orientation.w = 0.6, 0.8
    return msg


def test_without_tf2_msgs_one_info_line_and_no_publisher(monkeypatch):
    monkeypatch.setitem(sys.modules, 'tf2_msgs', None)          # absent, as in this venv
    monkeypatch.setitem(sys.modules, 'tf2_msgs.msg', None)
    node = RecordingNode()
    assert tf_wire.tf_publisher(node) is None
    assert node.logger.lines == [tf_wire.ABSENT] and node.publishers == []
    assert 'run.mcap' in tf_wire.ABSENT and '--foxglove' in tf_wire.ABSENT


def test_with_tf2_msgs_each_odometry_becomes_one_transform(monkeypatch):
    class TFMessage:                    # stand-in: tf2_msgs/msg/TFMessage's one field
        def __init__(self, transforms=()):
            self.transforms = list(transforms)
    package = types.ModuleType('tf2_msgs')
    package.msg = types.ModuleType('tf2_msgs.msg')
    package.msg.TFMessage = TFMessage
    monkeypatch.setitem(sys.modules, 'tf2_msgs', package)
    monkeypatch.setitem(sys.modules, 'tf2_msgs.msg', package.msg)
    node = RecordingNode()
    publish = tf_wire.tf_publisher(node, event_callbacks='quiet')
    assert node.logger.lines == []
    ((msg_type, topic, qos, kwargs),) = node.publishers
    assert (msg_type, topic, qos.depth) == (TFMessage, 'tf', 100)
    assert kwargs == {'event_callbacks': 'quiet'}
    odom = _odom()
    publish(odom)
    ((sent,),) = [m.transforms for m in node.sent]
    assert isinstance(sent, TransformStamped)
    assert (sent.header.stamp.sec, sent.header.stamp.nanosec) == (7, 125)
    assert (sent.header.frame_id, sent.child_frame_id) == ('odom', 'base_link')
    t, r = sent.transform.translation, sent.transform.rotation
    assert (t.x, t.y, t.z) == (1.25, -3.5, 0.0)
    assert (r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.6, 0.8)


@pytest.mark.ros
def test_the_sim_node_says_where_tf_is_when_it_cannot_publish_it(ros_context, capfd):
    ctx, _ = ros_context
    sim = SimNode(context=ctx, parameter_overrides=[Parameter('paused', value=True)])
    try:
        names = [name for name, _ in sim.get_publisher_names_and_types_by_node(
            'sim_node', '/')]
        if HAVE_TF2:
            assert sim._tf is not None and '/tf' in names
        else:
            assert sim._tf is None and '/tf' not in names
            err = capfd.readouterr().err
            assert err.count(tf_wire.ABSENT) == 1, err
    finally:
        sim.destroy_node()
