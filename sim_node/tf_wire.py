"""``tf`` on the wire where the ROS install can carry it: the sim's ``odom -> base_link``.

``tf2_msgs`` is not among the PyPI wheels this project installs, so it is looked for at run
time: on a ROS 2 install that has it (a real Jazzy), the sim publishes one
``tf2_msgs/msg/TFMessage`` per observation on ``tf`` (``/tf`` without a namespace), the
transform from the odometry's frame to its child frame at the odometry's stamp, the same pose;
without it, one INFO line says that tf is only in uhlm-graph's ``run.mcap`` and its live view
(which synthesize it from the odometry). Never a hard dependency.

The topic name is relative, as the sim's others: under a namespace (``/robot1/tf``) two robots
whose frames are both named ``odom`` and ``base_link`` do not fight over one tree (the
convention of multi-robot ROS set-ups, which remap ``/tf`` to ``tf``; RViz: set the TF topic).
QoS as tf2_ros's broadcaster: reliable, volatile, depth 100.
"""
from sim_node.qos import keep_last

TF_QOS = keep_last(100)
TOPIC = 'tf'
ABSENT = ('tf2_msgs is not installed: tf (odom -> base_link) is not published; it is in '
          "uhlm-graph's run.mcap and its live view (--foxglove), made from the odometry")


def tf_message_type():
    """tf2_msgs.msg.TFMessage, or None when this ROS install has no tf2_msgs."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage


def tf_publisher(node, event_callbacks=None):
    """A function ``publish(odom)`` that sends the transform of an Odometry message on ``tf``,
    or None (after one INFO line) when tf2_msgs is absent."""
    tf_type = tf_message_type()
    if tf_type is None:
        node.get_logger().info(ABSENT)
        return None
    from geometry_msgs.msg import TransformStamped
    kwargs = {} if event_callbacks is None else {'event_callbacks': event_callbacks}
    pub = node.create_publisher(tf_type, TOPIC, TF_QOS, **kwargs)

    def publish(odom):
        t = TransformStamped()
        t.header.stamp = odom.header.stamp
        t.header.frame_id = odom.header.frame_id
        t.child_frame_id = odom.child_frame_id
        p = odom.pose.pose.position
        t.transform.translation.x, t.transform.translation.y = p.x, p.y
        t.transform.translation.z = p.z
        t.transform.rotation = odom.pose.pose.orientation
        pub.publish(tf_type(transforms=[t]))
    return publish
