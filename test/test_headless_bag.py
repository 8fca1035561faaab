"""run_headless(..., bag=path): the run.mcap of a headless run, decoded with rclpy's deserializer
and the mcap reader, compared with the runner's own records (steps.csv's rows, episodes).
The comparison with a graph run's run.mcap, message for message, is in test_graph.py (the
parity test)."""
import math

from mcap.reader import make_reader
import pytest
from rclpy.serialization import deserialize_message
from test_graph_bag import decode_tf

from uhlm_ros.experiments import headless_bag
from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.navigation.wire import quaternion_to_yaw, stamp_key
from uhlm_ros.records import Decision, decode_status, Learned


def _type(name):
    import importlib
    package, _, cls = name.split('/')
    return getattr(importlib.import_module(package + '.msg'), cls)


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp('headless') / 'run.mcap'
    rec, _ = run_headless(RunConfig(world='one_obstacle', episodes=2, seed=1), bag=str(path))
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        messages = {}
        for _, channel, m in reader.iter_messages():
            name = schemas[channel.topic].name      # tf2_msgs is not installed: decode_tf
            msg = None if channel.topic == '/tf' else deserialize_message(m.data, _type(name))
            messages.setdefault(channel.topic, []).append((m.log_time, m.data, msg))
    return rec, schemas, messages


def test_every_channel_has_its_schema(run):
    _, schemas, messages = run
    assert {t: s.name for t, s in schemas.items()} == dict(headless_bag.TOPICS)
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    assert set(messages) == set(schemas)              # every channel carried messages


def test_observations_match_the_records(run):
    rec, _, messages = run
    rows = sorted(rec.steps.values(), key=lambda r: (r['episode'], r['step']))
    keys = sorted(rec.steps)
    scans, odoms, tfs = messages['/scan'], messages['/odom'], messages['/tf']
    assert len(scans) == len(odoms) == len(tfs) == len(rows) > 100
    for (t_scan, _, scan), (t_odom, _, odom), (t_tf, tf_data, _), key, row in zip(
            scans, odoms, tfs, keys, rows):
        assert t_scan == t_odom == t_tf == key == stamp_key(odom.header.stamp) == stamp_key(
            scan.header.stamp)                        # logged at the stamp: sim time
        assert scan.header.frame_id == 'base_link' and len(scan.ranges) == 12
        assert scan.angle_min == pytest.approx(-math.pi)
        assert scan.angle_increment == pytest.approx(2 * math.pi / 12)
        assert all(r > 0 for r in scan.ranges)
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        assert (odom.header.frame_id, odom.child_frame_id) == ('odom', 'base_link')
        assert (p.x, p.y) == (float(row['x']), float(row['y']))
        assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(float(row['yaw']),
                                                                      abs=1e-12)
        ((sec, nanosec, frame, child, translation, rotation),) = decode_tf(tf_data)
        assert (sec * 10**9 + nanosec, frame, child) == (key, 'odom', 'base_link')
        assert translation == (p.x, p.y, p.z) and rotation == (q.x, q.y, q.z, q.w)
    # the odometry's twist is the step before's: 0 at each episode's first observation
    firsts = [odom for (_, _, odom), row in zip(odoms, rows) if row['step'] == 0]
    assert len(firsts) == 2 and all(o.twist.twist.linear.x == 0.0 for o in firsts)
    # and within an episode the command of the step before, as the world carried it out
    # (the speed is lower only where the robot was blocked)
    cmds = [m for _, _, m in messages['/cmd_vel']]
    pairs = [(odom.twist.twist, cmd) for (_, _, odom), row, cmd in zip(odoms[1:], rows[1:], cmds)
             if row['step'] != 0]
    assert all(t.angular.z == c.angular.z for t, c in pairs)
    assert sum(abs(t.linear.x - c.linear.x) < 0.01 for t, c in pairs) > 0.9 * len(pairs)
    assert any(t.linear.x > 0 for t, _ in pairs)


def test_commands_awards_and_step_records_match_the_records(run):
    rec, _, messages = run
    rows = [rec.steps[k] for k in sorted(rec.steps)]
    cmds = [m for _, _, m in messages['/cmd_vel']]
    assert len(cmds) == len(rows)
    for cmd, row in zip(cmds, rows):
        if row['mode'] != 'terminal':
            assert (cmd.linear.x, cmd.angular.z) == (float(row['linear']),
                                                     float(row['angular']))
    awards = {stamp_key(m.header.stamp): m.vector for _, _, m in messages['/award']}
    recorded = {k: r['award'] for k, r in rec.steps.items() if r['award'] != ''}
    assert set(awards) == set(recorded) and len(awards) > 100
    for key, vector in awards.items():
        assert vector.x == float(recorded[key]), key
    decisions, learned = [], []
    for _, _, msg in messages['/uhlm/steps']:
        for s in msg.status:
            record = decode_status(s.name, s.message, stamp_key(msg.header.stamp),
                                   {kv.key: kv.value for kv in s.values})
            (decisions if isinstance(record, Decision) else learned).append(record)
    assert [d.key for d in decisions] == sorted(rec.steps)
    for d, row in zip(decisions, rows):
        assert (d.mode if row['mode'] != 'terminal' else 'terminal') == row['mode']
        assert d.clusters == int(row['clusters']) and (d.x, d.y) == (float(row['x']),
                                                                     float(row['y']))
    assert learned and all(isinstance(x, Learned) for x in learned)
    assert {x.key for x in learned} <= set(recorded)


def test_episode_events_and_goal_match_the_episodes(run):
    rec, _, messages = run
    events = []
    for _, _, msg in messages['/episode']:
        for s in msg.status:
            events.append(decode_status(s.name, s.message, stamp_key(msg.header.stamp),
                                        {kv.key: kv.value for kv in s.values}))
    starts = [e for e in events if e.event == 'start']
    ends = [e for e in events if e.ends_episode]
    assert [e.episode for e in starts] == [e.episode for e in rec.episodes]
    assert all(e.steps == 0 and e.world == 'one_obstacle' for e in starts)
    for end, episode in zip(ends, rec.episodes):
        assert (end.episode, end.event, end.steps) == (episode.episode, episode.outcome,
                                                       episode.steps)
        assert end.path_length == pytest.approx(episode.path_length)
        assert end.collisions == episode.collisions
    first_keys = sorted(k for k, r in rec.steps.items() if r['step'] == 0)
    assert [e.key for e in starts] == first_keys
    goals = [m for _, _, m in messages['/current_goal']]
    assert len(goals) == 2
    from sim_node.world import load_world, World
    goal = World(load_world('one_obstacle'), seed=1).goal
    assert {(g.pose.position.x, g.pose.position.y) for g in goals} == {tuple(goal)}


def test_a_bag_that_cannot_be_written_is_an_error_before_any_step(tmp_path):
    with pytest.raises(OSError):
        run_headless(RunConfig(episodes=1), bag=str(tmp_path / 'no' / 'such' / 'run.mcap'))


def test_uhlm_experiments_bag_replays_one_cells_learning_phase(tmp_path, capsys):
    from uhlm_ros.experiments.cells import run_cell, SweepConfig
    from uhlm_ros.experiments.cli import main
    assert main(['--bag', 'rules_simple/one_obstacle/1', '--episodes', '2', '--repeat', '0',
                 '--out', str(tmp_path)]) == 0
    path = tmp_path / 'bags' / 'rules_simple__one_obstacle__001.mcap'
    assert str(path) in capsys.readouterr().out
    with open(path, 'rb') as f:
        from diagnostic_msgs.msg import DiagnosticArray
        ends = []
        for _, _, m in make_reader(f).iter_messages(topics=['/episode']):
            s = deserialize_message(m.data, DiagnosticArray).status[0]
            values = {kv.key: kv.value for kv in s.values}
            if s.message != 'start':
                ends.append((s.message, int(values['steps'])))
    config = SweepConfig(conditions=('rules_simple',), worlds=('one_obstacle',), seeds=2,
                         episodes=2, repeat=0)
    cell = run_cell(config, 'rules_simple', 'one_obstacle', 1)
    assert ends == [(e['outcome'], e['steps']) for e in cell['phases']['learn']['episodes']]


@pytest.mark.parametrize('cell,expect', [
    ('rules_simple/one_obstacle', 'not CONDITION/WORLD/SEED'),
    ('rules_simple/one_obstacle/x', 'not CONDITION/WORLD/SEED'),
    ('nosuch/one_obstacle/0', 'unknown condition nosuch'),
    ('rules_simple/nosuch_world/0', 'unknown world nosuch_world'),
])
def test_uhlm_experiments_bag_refuses_a_bad_cell_in_one_line(cell, expect, tmp_path, capsys):
    from uhlm_ros.experiments.cli import main
    assert main(['--bag', cell, '--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and expect in err, err
