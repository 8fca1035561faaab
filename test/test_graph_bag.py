"""run.mcap: the bag writer (schemas, channels, CDR of the synthesized /tf, a file left unclosed)
and one uhlm-graph run whose bag holds every message of its steps."""
import csv
import json
import struct

from mcap.reader import make_reader
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from uhlm_ros.graph import bag
from uhlm_ros.graph.cli import parse_args


def _scan(i):
    from sensor_msgs.msg import LaserScan
    msg = LaserScan()
    msg.header.frame_id = 'base_link'
    msg.header.stamp.sec, msg.header.stamp.nanosec = i, 500
    msg.angle_min, msg.angle_max, msg.angle_increment = -1.5, 1.5, 0.1
    msg.range_max = 4.0
    msg.ranges = [0.5 + 0.01 * k + i for k in range(31)]
    return msg


def _odom(i):
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.header.stamp.sec, msg.header.stamp.nanosec = 10 + i, 250 * i
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = 1.0 + i, -2.5, 0.0
    p.orientation.z, p.orientation.w = 0.6, 0.8
    msg.pose.covariance = [float(k) for k in range(36)]
    msg.twist.twist.linear.x = 0.3
    return msg


def decode_tf(data):
    """A test-side decoder of a serialized tf2_msgs/msg/TFMessage (little-endian CDR)."""
    assert data[:4] == b'\x00\x01\x00\x00'
    payload = data[4:]
    pos = 0

    def take(fmt, align):
        nonlocal pos
        pos += -pos % align
        values = struct.unpack_from('<' + fmt, payload, pos)
        pos += struct.calcsize('<' + fmt)
        return values

    def string():
        nonlocal pos
        (n,) = take('I', 4)
        assert payload[pos + n - 1] == 0            # NUL-terminated, length counts it
        text = payload[pos:pos + n - 1].decode()
        pos += n
        return text

    out = []
    (count,) = take('I', 4)
    for _ in range(count):
        sec, nanosec = take('iI', 4)
        frame, child = string(), string()
        translation = take('3d', 8)
        rotation = take('4d', 8)
        out.append((sec, nanosec, frame, child, translation, rotation))
    assert pos == len(payload)
    return out


def test_message_definition_lists_each_dependency_once_after_the_type():
    text = bag.message_definition('nav_msgs/msg/Odometry')
    assert text.startswith(bag.msg_text('nav_msgs/Odometry'))
    names = [line[len('MSG: '):] for line in text.splitlines() if line.startswith('MSG: ')]
    assert sorted(names) == sorted(set(names))
    assert set(names) == {
        'std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/PoseWithCovariance',
        'geometry_msgs/Pose', 'geometry_msgs/Point', 'geometry_msgs/Quaternion',
        'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist', 'geometry_msgs/Vector3'}
    for line_before in [text.splitlines()[i - 1] for i, line in enumerate(text.splitlines())
                        if line.startswith('MSG: ')]:
        assert line_before == '=' * 80
    # constants (Marker's `int32 ARROW=0`) are not types; same-package names are resolved
    markers = bag.message_definition('visualization_msgs/msg/MarkerArray')
    assert 'MSG: visualization_msgs/Marker\n' in markers
    assert 'MSG: std_msgs/ColorRGBA\n' in markers
    assert 'ARROW' not in ''.join(bag.field_types(bag.msg_text('visualization_msgs/Marker'),
                                                  'visualization_msgs'))


def test_tf_definition_is_written_here_and_completed_from_geometry_msgs():
    text = bag.message_definition(bag.TF_TYPE)
    assert text.startswith('geometry_msgs/TransformStamped[] transforms\n')
    for name in ('geometry_msgs/TransformStamped', 'geometry_msgs/Transform',
                 'geometry_msgs/Vector3', 'geometry_msgs/Quaternion', 'std_msgs/Header',
                 'builtin_interfaces/Time'):
        assert '\nMSG: %s\n' % name in text, name


def test_odometry_pose_is_read_at_its_cdr_offsets():
    for frame, child in (('odom', 'base_link'), ('o', ''), ('world_frame', 'robot/base')):
        msg = _odom(3)
        msg.header.frame_id, msg.child_frame_id = frame, child
        sec, nanosec, f, c, position, orientation = bag.odometry_pose(serialize_message(msg))
        assert (sec, nanosec, f, c) == (13, 750, frame, child)
        assert position == (4.0, -2.5, 0.0)
        assert orientation == (0.0, 0.0, 0.6, 0.8)
    with pytest.raises(ValueError):
        bag.odometry_pose(b'\x00\x01\x00\x00\x01')
    with pytest.raises(ValueError):
        bag.odometry_pose(serialize_message(_odom(0))[:40])


def test_transform_stamped_cdr_is_what_rclpy_decodes():
    """The element of the synthesized TFMessage, checked against rclpy's own decoder."""
    from geometry_msgs.msg import TransformStamped
    data = bag.transform_stamped_cdr(7, 99, 'odom', 'base_link', (1.5, -2.0, 0.25),
                                     (0.0, 0.0, 0.6, 0.8))
    msg = deserialize_message(data, TransformStamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 99)
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
    t, r = msg.transform.translation, msg.transform.rotation
    assert (t.x, t.y, t.z) == (1.5, -2.0, 0.25)
    assert (r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.6, 0.8)


def test_bag_round_trip(tmp_path):
    path = str(tmp_path / 'run.mcap')
    scans = [_scan(i) for i in range(5)]
    odoms = [_odom(i) for i in range(3)]
    with bag.BagWriter(path) as writer:
        t = 1_000_000_000
        for i, scan in enumerate(scans):
            writer.write('/robot1/scan', 'sensor_msgs/msg/LaserScan', serialize_message(scan),
                         t + 10 * i)
            if i < len(odoms):
                data = serialize_message(odoms[i])
                writer.write('/robot1/odom', 'nav_msgs/msg/Odometry', data, t + 10 * i + 1)
                writer.write('/tf', bag.TF_TYPE, bag.tf_from_odometry(data), t + 10 * i + 1)
    assert writer.info()['messages'] == 11 and writer.info()['bytes'] > 0
    with open(path, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {'sensor_msgs/msg/LaserScan', 'nav_msgs/msg/Odometry',
                                bag.TF_TYPE}
        for s in schemas.values():
            assert s.encoding == 'ros2msg'
            assert 'MSG: std_msgs/Header\n' in s.data.decode()
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {'/robot1/scan', '/robot1/odom', '/tf'}
        assert {c.message_encoding for c in channels.values()} == {'cdr'}
        assert schemas['sensor_msgs/msg/LaserScan'].id == channels['/robot1/scan'].schema_id
        counts = {channels_topic: summary.statistics.channel_message_counts[c.id]
                  for channels_topic, c in channels.items()}
        assert counts == {'/robot1/scan': 5, '/robot1/odom': 3, '/tf': 3}
        assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {
            'zstd'}
        read = list(reader.iter_messages())
    times = [m.log_time for _, _, m in read]
    assert times == sorted(times) and times[0] == 1_000_000_000
    assert all(m.publish_time == m.log_time for _, _, m in read)
    from sensor_msgs.msg import LaserScan
    got = [deserialize_message(m.data, LaserScan) for _, c, m in read if c.topic == '/robot1/scan']
    for a, b in zip(got, scans):
        assert a.header.frame_id == b.header.frame_id
        assert (a.header.stamp.sec, a.header.stamp.nanosec) == (b.header.stamp.sec, 500)
        assert list(a.ranges) == pytest.approx(list(b.ranges))
        assert (a.angle_min, a.angle_increment, a.range_max) == pytest.approx((-1.5, 0.1, 4.0))
    assert len(got) == 5
    tfs = [decode_tf(m.data) for _, c, m in read if c.topic == '/tf']
    for (tf,), odom in zip(tfs, odoms):
        sec, nanosec, frame, child, translation, rotation = tf
        assert (sec, nanosec) == (odom.header.stamp.sec, odom.header.stamp.nanosec)
        assert (frame, child) == ('odom', 'base_link')
        p = odom.pose.pose
        assert translation == (p.position.x, p.position.y, p.position.z)
        assert rotation == (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)


def test_a_bag_whose_writer_never_closed_is_read_up_to_its_last_chunk(tmp_path):
    path = str(tmp_path / 'killed.mcap')
    writer = bag.BagWriter(path, chunk_size=4096)
    data = [serialize_message(_scan(i)) for i in range(60)]
    for i, d in enumerate(data):
        writer.write('/scan', 'sensor_msgs/msg/LaserScan', d, 1000 + i)
    # no close(): what a killed process leaves (the writer's stream is flushed per chunk)
    with open(path, 'rb') as f:
        with pytest.raises(Exception):
            make_reader(f).get_summary()            # no footer: the seeking reader refuses
    heard = bag.read_unfinished(path)
    assert 0 < len(heard) < 60                      # the open chunk is not on disk yet
    assert [t for _, t, _ in heard] == list(range(1000, 1000 + len(heard)))
    assert [d for _, _, d in heard] == data[:len(heard)]
    writer.close()
    assert len(bag.read_unfinished(path)) == 60


def test_no_bag_option():
    assert parse_args([]).bag is True
    assert parse_args(['--no-bag']).bag is False


def test_a_missing_message_definition_refuses_the_bag_and_leaves_no_file(tmp_path,
                                                                         monkeypatch):
    """start_bag registers every channel first: a definition it cannot find raises there,
    before any node starts, and the half-made file is removed (uhlm-graph then stops with
    'cannot record run.mcap: ...')."""
    import os

    from uhlm_ros.graph.monitor import GraphMonitor

    def missing(type_name):
        raise LookupError('no definition of %s' % type_name)
    monkeypatch.setattr(bag, 'message_definition', missing)
    monitor = GraphMonitor(domain_id=int(os.environ['ROS_DOMAIN_ID']), node_name='bag_probe')
    path = tmp_path / 'run.mcap'
    try:
        with pytest.raises(LookupError, match='no definition'):
            monitor.start_bag(str(path))
        assert monitor.bag is None and monitor.bag_info() is None and not path.exists()
    finally:
        monitor.close()


@pytest.mark.multiprocess
@pytest.mark.slow
def test_a_graph_run_records_every_step_in_its_bag(graph_run):
    proc, out, _ = graph_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['bag']['path'] == str(out / 'run.mcap')
    assert summary['bag']['bytes'] == (out / 'run.mcap').stat().st_size
    steps = list(csv.DictReader(open(out / 'steps.csv')))
    decisions = [r for r in steps if r['mode'] != 'terminal']
    with open(out / 'run.mcap', 'rb') as f:
        reader = make_reader(f)
        summary_mcap = reader.get_summary()
        by_id = summary_mcap.channels
        counts = {by_id[i].topic: n for i, n in
                  summary_mcap.statistics.channel_message_counts.items()}
        types = {c.topic: summary_mcap.schemas[c.schema_id].name for c in by_id.values()}
        tfs = [decode_tf(m.data)[0] for _, _, m in reader.iter_messages(topics=['/tf'])]
    assert summary['bag']['messages'] == sum(counts.values())
    assert types['/scan'] == 'sensor_msgs/msg/LaserScan'
    assert types['/tf'] == bag.TF_TYPE
    assert set(types) >= {'/scan', '/odom', '/cmd_vel', '/award', '/award_components',
                          '/uhlm/steps', '/episode', '/current_goal', '/tf'}
    assert counts['/scan'] >= len(steps) and counts['/odom'] >= len(steps)
    assert counts['/tf'] == counts['/odom']
    assert counts['/cmd_vel'] >= len(decisions)
    assert counts['/award'] >= sum(1 for r in steps if r['award'] != '')
    assert counts['/uhlm/steps'] >= len(steps)          # a decision record per observation
    assert counts['/episode'] >= 4                       # two starts, two ends
    # every observed pose is in the tf tree: odom -> base_link at the odometry's stamp
    assert {(frame, child) for _, _, frame, child, _, _ in tfs} == {('odom', 'base_link')}
    poses = {(round(t[0], 9), round(t[1], 9)) for _, _, _, _, t, _ in tfs}
    for row in steps:
        assert (round(float(row['x']), 9), round(float(row['y']), 9)) in poses, row
