"""SimNode with several robots in one world, in-process on an isolated Context: per-robot topics
and frames, lockstep over every robot, robots that see each other and collide, shared episodes."""
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan
from test_sim_node import CommandProbe, ns, SimGraph
from test_world_robots import TWO
import yaml

from sim_node.qos import LATCHED_1, MONITOR_EVENTS

pytestmark = pytest.mark.ros


class RobotProbe(CommandProbe):
    """Records one robot's topics (in the sim's namespace, under the robot's prefix)."""

    def __init__(self, context, name):
        super().__init__('probe_' + name, context=context)
        self.scans, self.odoms, self.events, self.collisions, self.goals = [], [], [], [], []
        pre = '/%s/' % name
        self.create_subscription(LaserScan, pre + 'scan', self.scans.append, 10)
        self.create_subscription(Odometry, pre + 'odom', self.odoms.append, 10)
        self.create_subscription(DiagnosticArray, pre + 'episode', self.events.append,
                                 MONITOR_EVENTS)
        self.create_subscription(PointStamped, pre + 'collision', self.collisions.append, 10)
        self.create_subscription(PoseStamped, pre + 'current_goal', self.goals.append,
                                 LATCHED_1)
        self.cmd = self.create_publisher(Twist, pre + 'cmd_vel', 1)
        self.auto = None        # (linear, angular) answered to every new scan


@pytest.fixture
def two_robots(ros_context, spin, tmp_path):
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(TWO))
    graph = SimGraph(ros_context, spin)

    def make(**params):
        params.setdefault('world', str(path))
        return graph.start(lambda ctx: [RobotProbe(ctx, 'robot1'), RobotProbe(ctx, 'robot2')],
                           **params)

    yield make, graph.run
    graph.close()


def got(probes, k):
    """A condition: every probe has k scans and k odometries."""
    return lambda: all(len(p.scans) >= k and len(p.odoms) >= k for p in probes)


def test_each_robot_has_its_own_prefixed_topics_and_frames(two_robots):
    make, run = two_robots
    sim, (p1, p2) = make()
    assert [port.name for port in sim.ports] == ['robot1', 'robot2']
    assert run(lambda: p1.goals and p2.goals)
    # Each robot's topics carry only that robot: its own pose, goal and frames.
    assert (p1.odoms[0].pose.pose.position.x, p2.odoms[0].pose.pose.position.x) == (4.0, 8.0)
    assert (p1.goals[-1].pose.position.x, p2.goals[-1].pose.position.x) == (11.0, 1.0)
    for probe, name in ((p1, 'robot1'), (p2, 'robot2')):
        assert probe.scans[0].header.frame_id == name + '/base_link'
        assert probe.odoms[0].header.frame_id == name + '/odom'
        assert probe.odoms[0].child_frame_id == name + '/base_link'
        assert probe.goals[-1].header.frame_id == name + '/odom'
        values = {kv.key: kv.value for kv in probe.events[0].status[0].values}
        assert probe.event_names()[0] == 'start' and values['robot'] == name
    # They see each other: straight ahead (beam 6 of 12) is the other's disc, not the far wall.
    assert p1.scans[0].ranges[6] == pytest.approx(4.0 - 0.25, abs=1e-5)
    assert p2.scans[0].ranges[6] == pytest.approx(4.0 - 0.2, abs=1e-5)
    # Nothing reached the unprefixed names.
    names = dict(sim.get_topic_names_and_types())
    assert '/scan' not in names and '/robot1/scan' in names and '/robot2/cmd_vel' in names


def test_lockstep_waits_for_every_robot_then_steps_all(two_robots):
    make, run = two_robots
    sim, (p1, p2) = make(lockstep_timeout=30.0)
    p1.send(0.5)
    assert not run(lambda: len(p1.scans) >= 2, 0.5)      # robot2 has not answered: no step
    assert sim.world.robots[0].steps == 0
    p2.send(0.5)
    assert run(got((p1, p2), 2))
    assert ns(p1.scans[1].header.stamp) == ns(p2.scans[1].header.stamp)
    assert [r.steps for r in sim.world.robots] == [1, 1]
    assert p1.odoms[1].pose.pose.position.x == pytest.approx(4.25)
    assert p2.odoms[1].pose.pose.position.x == pytest.approx(7.75)


def test_robots_that_drive_at_each_other_both_report_the_collision(two_robots):
    make, run = two_robots
    sim, (p1, p2) = make(lockstep_timeout=30.0)
    for k in range(2, 10):
        p1.send(1.0)
        p2.send(1.0)
        assert run(got((p1, p2), k))
    assert run(lambda: p1.collisions and p2.collisions)
    assert p1.collisions[0].header.frame_id == 'robot1/odom'
    assert p2.collisions[0].header.frame_id == 'robot2/odom'
    assert ns(p1.collisions[0].header.stamp) == ns(p2.collisions[0].header.stamp)
    gap = p2.odoms[-1].pose.pose.position.x - p1.odoms[-1].pose.pose.position.x
    assert 0.45 <= gap <= 0.55 + 1e-6


def test_a_robot_at_its_goal_waits_for_the_others_then_all_start_again(two_robots):
    # robot2's goal right behind it, robot1's far away: robot2 ends first and then waits.
    make, run = two_robots
    sim, (p1, p2) = make(lockstep_timeout=30.0)
    sim.world.robots[1].set_goal(8.5, 3.0)
    p1.send(0.0)
    p2.send(-1.0)                                # backwards, 0.5 m: into its goal
    assert run(lambda: 'goal' in p2.event_names())
    assert run(got((p1, p2), 2))
    assert sim.world.robots[1].done and not sim.world.robots[0].done
    p2.send(0.0)                                 # answers its terminal observation
    scans2 = len(p2.scans)
    for k in range(3):
        p1.send(0.0)                            # robot1 alone goes on
        assert run(lambda: len(p1.scans) >= 3 + k)
    assert len(p2.scans) == scans2              # robot2 parked: no more observations
    assert sim.world.episode == 0
    sim.world.robots[0].set_goal(4.2, 3.0)      # now robot1 finishes too (within 0.3)
    p1.send(0.0)
    assert run(lambda: 'goal' in p1.event_names())
    p1.send(0.0)                                # the terminal answer: the next episode
    assert run(lambda: p1.event_names().count('start') >= 2
               and p2.event_names().count('start') >= 2 and len(p2.scans) > scans2)
    assert sim.world.episode == 1


def test_robots_parameter_keeps_the_first_robots(two_robots):
    make, run = two_robots
    sim, (p1, p2) = make()
    result = sim.set_parameters([Parameter('robots', value=3)])[0]
    assert not result.successful and 'lists 2 robots; 3 asked for' in result.reason
    assert sim.set_parameters([Parameter('robots', value=1)])[0].successful
    assert run(lambda: len(sim.ports) == 1)
    assert [port.name for port in sim.ports] == ['robot1']
    # The sim's own publishers: robot2's are gone (the probes still read those names).

    def published():
        return dict(sim.get_publisher_names_and_types_by_node('sim_node', '/'))
    assert run(lambda: '/robot2/scan' not in published() and '/robot1/scan' in published())
    assert run(lambda: p2.event_names()[-1:] == ['aborted'])
