"""uhlm-graph --foxglove: the live view (a Foxglove WebSocket server fed by the monitor's raw
readers), connected to in-process as the Foxglove app would (websocket-client, the
``foxglove.sdk.v1`` subprotocol), its path and episodes channels, the shipped layout and the
refusal without the [viz] extra."""
import json
import os
import struct
import sys

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from test_graph_bag import _odom, _scan, decode_tf

from uhlm_ros.graph import bag
from uhlm_ros.graph import foxglove as live
from uhlm_ros.graph.cli import parse_args, run
from uhlm_ros.graph.monitor import BAG_TOPICS, GraphMonitor, TF_TOPIC
from uhlm_ros.graph.supervision import GraphLayout

pytest.importorskip('foxglove', reason='the [viz] extra (requirements.txt installs it)')
websocket = pytest.importorskip('websocket')

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), '..'))
SUBPROTOCOL = 'foxglove.sdk.v1'


class Client:
    """A minimal Foxglove WebSocket client: the JSON control messages and binary messageData."""

    def __init__(self, port):
        self.ws = websocket.create_connection('ws://127.0.0.1:%d' % port,
                                              subprotocols=[SUBPROTOCOL], timeout=10)
        self.info = self.json('serverInfo')
        self.channels = {}

    def json(self, op):
        while True:
            msg = self.ws.recv()
            if isinstance(msg, str) and json.loads(msg)['op'] == op:
                return json.loads(msg)

    def advertised(self, n):
        """Wait until ``n`` channels are advertised; {topic: channel}."""
        while len(self.channels) < n:
            for channel in self.json('advertise')['channels']:
                self.channels[channel['topic']] = channel
        return self.channels

    def subscribe(self, *topics):
        subs = [{'id': k, 'channelId': self.channels[t]['id']} for k, t in enumerate(topics)]
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        return {s['id']: t for s, t in zip(subs, topics)}

    def message(self, timeout=10.0):
        """(subscription id, log time ns, payload) of the next messageData (opcode 1), or None
        after ``timeout`` s."""
        self.ws.settimeout(timeout)
        try:
            while True:
                msg = self.ws.recv()
                if isinstance(msg, bytes) and msg[0] == 1:
                    sub, log_time = struct.unpack_from('<IQ', msg, 1)
                    return sub, log_time, msg[13:]
        except websocket.WebSocketTimeoutException:
            return None
        finally:
            self.ws.settimeout(10.0)

    def close(self):
        self.ws.close()


def expected_topics(layout):
    return {layout.resolve(node, name) for node, name, _, _ in BAG_TOPICS} | {
        TF_TOPIC, layout.resolve('sim_node', 'uhlm/path'),
        layout.resolve('sim_node', 'uhlm/episodes')}


@pytest.fixture
def monitor():
    m = GraphMonitor(domain_id=int(os.environ['ROS_DOMAIN_ID']), node_name='live_probe',
                     namespace='/robot1')
    yield m
    m.close()


def test_the_live_view_advertises_every_channel_and_serves_the_monitors_messages(monitor):
    view = monitor.start_live(0)
    assert view.port > 0 and view.url == 'ws://localhost:%d' % view.port
    client = Client(view.port)
    try:
        assert 'time' in client.info['capabilities']
        want = expected_topics(monitor.layout)
        assert '/robot1/scan' in want and '/tf' in want       # resolved; /tf stays global
        channels = client.advertised(len(want))
        assert set(channels) == want
        types = {monitor.layout.resolve(n, t): ty for n, t, ty, _ in BAG_TOPICS}
        types.update({TF_TOPIC: bag.TF_TYPE, '/robot1/uhlm/path': live.PATH_TYPE})
        for topic, type_name in types.items():
            c = channels[topic]
            assert (c['encoding'], c['schemaEncoding'], c['schemaName']) == (
                'cdr', 'ros2msg', type_name), c
            assert c['schema'] == bag.message_definition(type_name)
        assert channels['/robot1/uhlm/episodes']['encoding'] == 'json'

        subs = client.subscribe('/robot1/odom', '/tf', '/robot1/scan')
        odom = serialize_message(_odom(2))
        scan = serialize_message(_scan(1))
        import time
        deadline = time.monotonic() + 5
        got = {}
        while len(got) < 3 and time.monotonic() < deadline:
            # what the monitor's raw readers call: the odometry (and its /tf), then a scan
            # (again until the subscription has reached the server)
            monitor._bag_odom('/robot1/odom', odom)
            monitor._bag_write('/robot1/scan', 'sensor_msgs/msg/LaserScan', scan)
            while True:
                heard = client.message(timeout=0.3)
                if heard is None:
                    break
                got[subs[heard[0]]] = heard[1:]
        assert got['/robot1/odom'][1] == odom
        assert got['/robot1/scan'][1] == scan
        (tf,) = decode_tf(got['/tf'][1])
        assert tf[:4] == (12, 500, 'odom', 'base_link') and tf[4] == (3.0, -2.5, 0.0)
        # logged at sim time: the odometry's stamp, for every channel
        assert {t for t, _ in got.values()} == {12 * 10**9 + 500}
    finally:
        client.close()
    monitor.close()
    assert view.closed
    with pytest.raises(Exception):          # stopped: nothing listens on the port any more
        Client(view.port)


def test_the_path_follows_the_odometry_and_restarts_at_an_episode_start():
    from nav_msgs.msg import Path
    from sim_node.records import EpisodeEvent
    with live.LiveView(0) as view:
        client = Client(view.port)
        try:
            client.advertised(2)
            subs = client.subscribe(view.path_topic, view.episodes_topic)
            import time
            time.sleep(0.3)
            odoms = [_odom(i) for i in range(3)]
            for msg in odoms:
                view._path_sent = 0.0           # no throttling here
                view.write('/odom', live.ODOM_TYPE, serialize_message(msg))
            path = None
            while path is None or len(path.poses) < 3:
                sub, _, data = client.message()
                assert subs[sub] == view.path_topic
                path = deserialize_message(data, Path)
            assert path.header.frame_id == 'odom'
            assert [p.pose.position.x for p in path.poses] == [1.0, 2.0, 3.0]
            assert [(p.header.stamp.sec, p.header.stamp.nanosec) for p in path.poses] == [
                (10, 0), (11, 250), (12, 500)]
            # a start stamped at the third pose cuts the two before it, whatever arrives first
            view.episode(EpisodeEvent(key=12 * 10**9 + 500, event='start', episode=1))
            view._path_sent = 0.0
            view.write('/odom', live.ODOM_TYPE, serialize_message(_odom(3)))
            sub, _, data = client.message()
            assert [p.pose.position.x for p in deserialize_message(data, Path).poses] == [
                3.0, 4.0]
            view.episode(EpisodeEvent(key=1, event='goal', episode=1, steps=42,
                                      path_length=float('nan'), collisions=2))
            sub, _, data = client.message()
            assert subs[sub] == view.episodes_topic
            assert json.loads(data) == {'episode': 1, 'outcome': 'goal', 'steps': 42,
                                        'path_length': None, 'collisions': 2,
                                        'sim_time': None}
        finally:
            client.close()


def test_a_taken_port_is_a_clear_error():
    with live.LiveView(0) as first:
        with pytest.raises(live.VizError, match='cannot serve the live view on 127.0.0.1:%d'
                           % first.port):
            live.LiveView(first.port)


def test_without_the_extra_foxglove_is_refused_in_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, 'foxglove', None)          # import foxglove: ImportError
    with pytest.raises(live.VizUnavailable, match=r"pip install 'uhlm_ros\[viz\]'"):
        live.LiveView(0)
    args = parse_args(['--foxglove', '--out', str(tmp_path / 'run')])
    assert args.foxglove == live.DEFAULT_PORT
    assert run(args) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and live.PIN in err and "uhlm_ros[viz]" in err, err
    assert not (tmp_path / 'run').exists()                      # refused before anything


def test_foxglove_port_option():
    assert parse_args([]).foxglove is None
    assert parse_args(['--foxglove', '9000']).foxglove == 9000
    with pytest.raises(SystemExit):
        parse_args(['--foxglove', '70000'])


def _layout_topics(node, found):
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ('topics',) and isinstance(value, dict):
                found.update(value)
            elif key in ('value',) and isinstance(value, str) and value.startswith('/'):
                found.add(value.split('.', 1)[0])
            else:
                _layout_topics(value, found)
    elif isinstance(node, list):
        for item in node:
            _layout_topics(item, found)
    return found


def test_the_shipped_layout_shows_only_topics_the_live_view_serves():
    path = os.path.join(ROOT, 'viz', 'foxglove', live.LAYOUT_FILE)
    with open(path) as f:
        layout = json.load(f)
    panels = set(layout['configById'])
    assert {p.split('!')[0] for p in panels} == {'3D', 'Plot'}
    mosaic = json.dumps(layout['layout'])
    assert all('"%s"' % p in mosaic for p in panels)            # every panel is placed
    used = _layout_topics(layout['configById'], set())
    assert used <= expected_topics(GraphLayout()), used - expected_topics(GraphLayout())
    assert {'/scan', '/odom', '/uhlm/path', '/uhlm/cluster_markers', '/award',
            '/uhlm/episodes'} <= used
    assert live.layout_path() is not None


def test_a_message_the_view_cannot_serve_is_one_line_not_a_crash(capsys):
    with live.LiveView(0) as view:
        view.write('/x', 'no_such_pkg/msg/Nope', b'\x00\x01\x00\x00')
        view.write('/y', 'no_such_pkg/msg/Nope', b'')
        view.write('/odom', live.ODOM_TYPE, b'not cdr')      # logged as it is, no path
        assert view.errors == 2 and view._poses == []
    err = capsys.readouterr().err
    assert err.count('live view:') == 1 and 'no definition of no_such_pkg/Nope' in err, err
