"""The boundary-following rule base on small constructed scenes, loop detection, the model zone
decisions it leaves to a learner, and bug2."""
import math
import os

import numpy as np
import pytest

from sim_node.world import parse_world, World
from uhlm_ros.learners import make as make_learner
from uhlm_ros.learners.base import Learner
from uhlm_ros.learners.rules import RulesLearner
from uhlm_ros.navigation.actions import Action
from uhlm_ros.navigation.agent import Agent, AgentConfig
from uhlm_ros.navigation.boundary import (BoundaryConfig, BoundaryFollower, FOLLOW,
                                          follow_action, GO, LEFT_SIDE, RIGHT_SIDE)
from uhlm_ros.navigation.bug2 import Bug2, Bug2Config
from uhlm_ros.navigation.policy import MODEL, PolicyConfig, RULE
from uhlm_ros.navigation.wire import as_float32, through_odometry


def scene(obstacles, start, goal, size=(12.0, 12.0)):
    return parse_world(dict(size=list(size), robot=dict(radius=0.2, start=list(start)),
                            goal=dict(position=list(goal), radius=0.5), obstacles=obstacles))


# The boundary rule base itself (AgentConfig's default is the map rule base).
BOUNDARY = AgentConfig(rules='boundary')


def drive(spec, learner=None, steps=240, config=None, memory=None):
    """Run one episode with the agent (``memory``: its map memory); return (world, trajectory,
    agent)."""
    world = World(spec, seed=0)
    world.reset()
    agent = Agent(learner if learner is not None else RulesLearner(), config or AgentConfig(),
                  memory=memory)
    agent.end_episode()
    path = [world.pose[:2]]
    meta = [float(v) for v in as_float32([world.angle_min, world.angle_increment,
                                          world.range_min, world.range_max])]
    for k in range(steps):
        if world.done:
            break
        d = agent.decide(k, as_float32(world.scan()), *meta, through_odometry(world.pose),
                         world.goal)
        world.step(d.linear, d.angular)
        path.append(world.pose[:2])
    return world, np.array(path), agent


def box(cx, cy, w, h):
    return dict(type='box', center=[cx, cy], size=[w, h])


def sectors(default=6.0, **by_index):
    d = np.full(12, default)
    for k, v in by_index.items():
        d[int(k[1:])] = v
    return d


# ------------------------------------------------------------------ the follow step
def boxed_in():
    """Ahead and the left (the side away from a right wall) blocked."""
    return sectors(s3=0.6, s4=0.6, s5=0.4, s6=0.4, s7=0.4, s8=0.4, s9=0.5)


@pytest.mark.parametrize('scan,side,expected', [
    # a wall on the right at the follow distance: keep
    (sectors(s3=0.6, s4=0.69, s2=0.69, s5=1.2), RIGHT_SIDE, Action.KEEP),
    # too close: turn away (left); too far: turn toward (right)
    (sectors(s3=0.3, s4=0.35, s5=0.6), RIGHT_SIDE, Action.LEFT),
    (sectors(s3=1.5, s4=1.7, s2=1.7, s5=3.0), RIGHT_SIDE, Action.RIGHT),
    # too far but already heading toward the wall (60-degree beam half the 120-degree one): keep
    (sectors(s3=1.5, s4=1.2, s2=2.4, s5=3.0), RIGHT_SIDE, Action.KEEP),
    # the mirror image with the wall on the left
    (sectors(s9=0.6, s8=0.69, s10=0.69, s7=1.2), LEFT_SIDE, Action.KEEP),
    (sectors(s9=1.5, s8=1.7, s10=1.7, s7=3.0), LEFT_SIDE, Action.LEFT),
    # in the band: closing in on its near half turns back to parallel, drifting off on its far
    # half too; parallel in the band keeps
    (sectors(s9=0.5, s8=0.5, s10=1.0, s7=1.0), LEFT_SIDE, Action.RIGHT),
    (sectors(s9=0.7, s8=1.4, s10=0.7, s7=3.0), LEFT_SIDE, Action.LEFT),
    (sectors(s9=0.7, s8=0.81, s10=0.81, s7=1.4), LEFT_SIDE, Action.KEEP),
    # an inside corner: a wall ahead too: turn away from the followed side
    (sectors(s3=0.6, s4=0.69, s5=0.8, s6=0.5), RIGHT_SIDE, Action.LEFT),
    # boxed in (ahead and the away side blocked): the 180-degree escape
    (boxed_in(), RIGHT_SIDE, Action.BACK),
])
def test_follow_step_keeps_turns_toward_and_away(scan, side, expected):
    assert follow_action(scan, side, PolicyConfig(), BoundaryConfig()) == expected


def test_no_second_180_in_a_row():
    f = BoundaryFollower()
    f.start_follow(RIGHT_SIDE, (5.0, 5.0, 0.0), (9.0, 5.0))
    boxed = boxed_in()
    kind, action, _ = f.plan(boxed, (5.0, 5.0, 0.0), (9.0, 5.0))
    assert action == Action.BACK
    f.note_command((5.0, 5.0, 0.0), action)
    boxed[6] = 0.45            # the freest forward heading after the turn: ahead
    kind, action, reason = f.plan(boxed, (5.0, 5.0, math.pi), (9.0, 5.0))
    assert action != Action.BACK and reason == 'escape'


# ------------------------------------------------------------------ constructed scenes
def test_wall_on_one_side_is_followed_at_the_follow_distance():
    # a long wall along y = 4; the goal far beyond its end, on the other side
    spec = scene([box(6.0, 4.0, 10.0, 0.3)], (1.5, 4.8, 0.0), (11.0, 1.0))
    world, path, agent = drive(spec, steps=30)
    along = path[(path[:, 0] > 3.0) & (path[:, 0] < 9.0)]
    assert len(along) >= 10                            # it went along the wall...
    gap = along[:, 1] - 4.15                           # ...above it, at about follow_distance
    assert np.all(gap > 0.2) and np.median(gap) == pytest.approx(0.6, abs=0.25)
    assert world.collisions == 0


def test_inside_corner_turns_away_without_contact():
    # an L of walls: the robot drives along the lower wall into the corner with the end wall
    spec = scene([box(5.0, 4.0, 8.0, 0.3), box(8.85, 6.0, 0.3, 4.3)],
                 (2.0, 4.8, 0.0), (2.0, 10.0))
    world, path, agent = drive(spec, steps=80)
    assert world.collisions == 0
    assert world.outcome == 'goal'
    assert path[:, 0].max() < 8.7                      # never through the end wall


def test_outside_corner_is_rounded():
    # a box the robot hits side-on; the goal right behind it: round two outside corners
    spec = scene([box(6.0, 6.0, 1.0, 5.0)], (2.0, 6.0, 0.0), (9.5, 6.0))
    world, path, agent = drive(spec)
    assert world.outcome == 'goal' and world.collisions <= 1
    assert agent.follower.hits >= 1                    # it did follow the boundary


def test_u_open_away_from_the_start_is_left():
    # the goal inside a U whose opening faces away: the simple rules never get there
    u = [box(6.0, 6.0, 0.3, 4.0), box(7.5, 8.0, 3.3, 0.3), box(7.5, 4.0, 3.3, 0.3)]
    spec = scene(u, (2.0, 6.0, 0.0), (7.5, 6.0))
    world, path, agent = drive(spec)
    assert world.outcome == 'goal'
    simple, _, _ = drive(spec, config=AgentConfig(rules='simple'))
    assert simple.outcome != 'goal'


def test_gap_in_a_wall_is_found():
    # a wall across the room with an off-axis 1.4 m gap (gap centre at y = 10.3)
    spec = scene([box(6.0, 4.8, 0.3, 9.6), box(6.0, 11.3, 0.3, 1.4)], (2.0, 5.0, 0.0),
                 (10.0, 5.0))
    world, path, agent = drive(spec, steps=400)
    assert world.outcome == 'goal'
    crossing = path[np.argmax(path[:, 0] > 6.0)]
    assert 9.6 < crossing[1] < 11.0                   # it went through the gap


# ------------------------------------------------------------------ loop detection
def test_loop_detection_switches_side_then_leaves():
    f = BoundaryFollower(config=BoundaryConfig(loop_radius=0.5, loop_departure=1.5))
    f.start_follow(RIGHT_SIDE, (0.0, 0.0, 0.0), (10.0, 0.0))
    assert f.check_loop((0.3, 0.0)) == ''              # still at the hit point: no loop
    assert f.check_loop((2.0, 0.0)) == ''              # departed
    assert f.check_loop((0.2, 0.1)) == 'switch'        # back: the first loop switches side
    assert f.side == LEFT_SIDE and f.mode == FOLLOW
    assert f.check_loop((0.0, 0.2)) == ''              # the new hit point: must depart again
    assert f.check_loop((0.0, 2.5)) == ''
    assert f.check_loop((0.1, 0.1)) == 'leave'         # second loop: leave anyway
    assert f.mode == GO and f.d_hit == math.inf


def test_loop_that_misses_the_hit_point_is_detected_on_the_trail():
    # a square round an island, 2 m a side, never within loop_radius of the hit point
    f = BoundaryFollower(config=BoundaryConfig(loop_radius=0.5, loop_departure=2.5))
    f.start_follow(RIGHT_SIDE, (2.0, 0.2, 0.0), (20.0, 20.0))
    square = [(1.0 + 0.125 * i, 1.0, 0.0) for i in range(16)] + \
        [(3.0, 1.0 + 0.125 * i, math.pi / 2) for i in range(16)] + \
        [(3.0 - 0.125 * i, 3.0, math.pi) for i in range(16)] + \
        [(1.0, 3.0 - 0.125 * i, -math.pi / 2) for i in range(16)]
    events = []
    for pose in square + square[:4]:
        events.append(f.check_loop(pose))
        f.note_command(pose, Action.KEEP)
    assert events.count('switch') == 1
    assert events.index('switch') == len(square)       # first back on the trail, same heading
    assert f.side == LEFT_SIDE


def test_trail_ignores_a_crossing_with_another_heading():
    f = BoundaryFollower(config=BoundaryConfig(loop_radius=0.5, loop_departure=1.0))
    f.start_follow(RIGHT_SIDE, (0.0, -5.0, 0.0), (20.0, 20.0))
    path = [(0.125 * i, 0.0, 0.0) for i in range(40)] + \
        [(2.5, -2.0 + 0.125 * i, math.pi / 2) for i in range(40)]   # crosses (2.5, 0) north
    out = []
    for pose in path:
        out.append(f.check_loop(pose))
        f.note_command(pose, Action.KEEP)
    assert 'switch' not in out


def test_a_hit_near_an_earlier_hit_point_follows_the_other_side():
    f = BoundaryFollower()
    wall = sectors(s6=0.5, s5=0.58, s7=0.58)
    goal = (10.0, 0.0)
    f.act_hit(wall, (5.0, 0.0, 0.0), goal, side=LEFT_SIDE)
    f.leave((5.0, 3.0, 0.0))
    f.last_leave = None                                # not a re-hit right after a leave
    f.act_hit(wall, (5.3, 0.2, 0.0), goal)
    assert f.side == RIGHT_SIDE                        # the other way than last time here
    f.leave()
    f.act_hit(wall, (5.2, 0.1, 0.0), goal)
    assert f.side == LEFT_SIDE                         # and alternates on
    g = BoundaryFollower(config=BoundaryConfig(revisit_radius=0.0))
    g.act_hit(wall, (5.0, 0.0, 0.0), goal, side=LEFT_SIDE)
    g.leave()
    g.act_hit(wall, (5.3, 0.2, 0.0), goal)
    assert g.side == g.hit_side(wall, math.atan2(-0.2, 4.7))   # off: the rule base choice


def test_enclosed_goal_makes_the_follower_loop():
    # a closed ring around the goal: no leave point exists, so only loop detection acts
    ring = [box(8.0, 6.0, 0.3, 3.3), box(11.0, 6.0, 0.3, 3.3), box(9.5, 7.5, 3.3, 0.3),
            box(9.5, 4.5, 3.3, 0.3)]
    spec = scene(ring, (2.0, 6.0, 0.0), (9.5, 6.0), size=(14.0, 12.0))
    world, path, agent = drive(spec, steps=240, config=AgentConfig(rules='boundary'))
    assert world.outcome == 'timeout'
    assert np.all(np.isfinite(path))
    assert agent.follower.hits >= 2 or agent.follower.loops >= 1


# ------------------------------------------------------------------ the model zone
class Prefer(Learner):
    learns = True
    n_clusters = 0
    vigilance = 0.0

    def __init__(self, action):
        self.action = action
        self.calls = 0

    def predict(self, x):
        assert np.shape(x) == (15,)
        self.calls += 1
        y = np.full(4, 0.1)
        y[self.action] = 0.9
        return y

    def learn(self, x, award, y=None):
        return award


META = (-math.pi, math.pi / 6, 0.0, 6.0)
WALL_AHEAD = sectors(s6=0.5, s5=0.58, s7=0.58, s4=1.0, s8=1.0)


@pytest.mark.parametrize('action,side', [(Action.LEFT, RIGHT_SIDE), (Action.RIGHT, LEFT_SIDE)])
def test_side_at_a_hit_point_is_the_learners(action, side):
    agent = Agent(Prefer(action))
    d = agent.decide('k', WALL_AHEAD, *META, (5.0, 5.0, 0.0), (9.0, 5.0))
    assert agent.follower.mode == FOLLOW and agent.follower.side == side
    assert d.mode == MODEL and d.action == action and agent.expects_award('k')


def test_keep_at_a_hit_point_leaves_the_side_to_the_rules():
    agent = Agent(Prefer(Action.KEEP))
    d = agent.decide('k', WALL_AHEAD, *META, (5.0, 5.0, 0.0), (9.0, 6.0))
    assert agent.follower.side == RIGHT_SIDE           # goal on the left: turn left
    assert d.mode == RULE and not agent.expects_award('k')
    assert agent.learner.calls == 1                    # the learner was asked all the same


def test_band_choice_is_carried_out_when_safe_and_refused_otherwise():
    band = sectors(s6=1.2, s7=3.0, s5=3.0)             # an obstacle ahead between near and far
    agent = Agent(Prefer(Action.LEFT), BOUNDARY)
    d = agent.decide('a', band, *META, (5.0, 5.0, 0.0), (12.0, 5.0))
    assert d.mode == MODEL and d.action == Action.LEFT and agent.expects_award('a')
    back = Agent(Prefer(Action.BACK), BOUNDARY)                  # never a 180 in the band
    d = back.decide('b', band, *META, (5.0, 5.0, 0.0), (12.0, 5.0))
    assert d.mode == RULE and d.action == Action.KEEP and not back.expects_award('b')
    # a turn that would put the goal beyond model_max_bearing is refused
    right = Agent(Prefer(Action.RIGHT), BOUNDARY)
    d = right.decide('c', band, *META, (5.0, 5.0, 0.0), (5.0, 12.0))   # goal at +90 deg
    assert d.mode == RULE and d.action != Action.RIGHT


def test_rules_learner_is_the_rule_base_alone():
    spec = scene([box(6.0, 6.0, 1.0, 5.0)], (2.0, 6.0, 0.0), (9.5, 6.0))
    a, pa, _ = drive(spec, learner=make_learner('rules'))
    b, pb, _ = drive(spec, learner=RulesLearner())
    assert a.outcome == 'goal' and np.array_equal(pa, pb)


# ------------------------------------------------------------------ bug2
def test_bug2_m_line_and_u():
    b = Bug2()
    b.start = (0.0, 0.0)
    assert b.m_line_distance((5.0, 1.0), (10.0, 0.0)) == pytest.approx(1.0)
    assert b.m_line_distance((12.0, 0.0), (10.0, 0.0)) == pytest.approx(2.0)
    u = [box(6.0, 6.0, 0.3, 4.0), box(7.5, 8.0, 3.3, 0.3), box(7.5, 4.0, 3.3, 0.3)]
    spec = scene(u, (2.0, 6.0, 0.0), (7.5, 6.0))
    world, path, agent = drive(spec, config=AgentConfig(rules='bug2'))
    assert world.outcome == 'goal'
    with pytest.raises(ValueError, match='m_line_tolerance'):
        Bug2Config(m_line_tolerance=-1.0)


def test_bug2_resets_its_m_line_each_episode():
    agent = Agent(RulesLearner(), AgentConfig(rules='bug2'))
    b = agent.bug2
    b.act(np.full(12, 6.0), (1.0, 1.0, 0.0), (5.0, 1.0))
    assert b.start == (1.0, 1.0)
    agent.end_episode()
    assert b.start is None and b.mode == GO


def test_boundary_config_refuses_bad_values():
    with pytest.raises(ValueError):
        BoundaryConfig(follow_band=0.7, follow_distance=0.6)
    with pytest.raises(ValueError):
        BoundaryConfig(loop_radius=2.0, loop_departure=1.0)
    with pytest.raises(ValueError):
        BoundaryConfig(leave_margin=math.nan)
    with pytest.raises(ValueError):
        AgentConfig(rules='clever')


def test_a_new_config_reaches_the_follower_and_bug2():
    agent = Agent(RulesLearner())
    agent.config = AgentConfig(policy=PolicyConfig(obstacle_near=0.9),
                               boundary=BoundaryConfig(follow_distance=0.8))
    assert agent.follower.policy.obstacle_near == 0.9
    assert agent.follower.config.follow_distance == 0.8
    agent = Agent(RulesLearner(), AgentConfig(
        rules='bug2', policy=PolicyConfig(obstacle_near=0.8), bug2=Bug2Config(0.3)))
    assert agent.bug2.policy.obstacle_near == 0.8 and agent.bug2.m_line_tolerance == 0.3


def test_parameters_reach_the_boundary_config():
    from uhlm_ros.params import agent_config, check_values, controller_params
    values = check_values(controller_params(), {'boundary.follow_distance': 0.9,
                                                'boundary.side_open_margin': 2.5,
                                                'boundary.loop_departure': 3.0,
                                                'rules': 'simple'})
    cfg = agent_config(values)
    assert cfg.rules == 'simple' and cfg.boundary.follow_distance == 0.9
    assert cfg.boundary.side_open_margin == 2.5 and cfg.boundary.loop_departure == 3.0
    # the controller's default is the map rule base
    assert agent_config(check_values(controller_params(), {})).rules == 'map'


def test_the_flat_names_are_aliases_for_one_release():
    import pytest
    from uhlm_ros.params import agent_config, check_values, controller_params
    with pytest.warns(DeprecationWarning, match='follow_distance is now boundary.follow_distance'):
        values = check_values(controller_params(), {'follow_distance': 0.9})
    assert agent_config(values).boundary.follow_distance == 0.9
    with pytest.raises(ValueError, match='given twice'):
        check_values(controller_params(), {'follow_distance': 0.9,
                                           'boundary.follow_distance': 0.8})


# ------------------------------------------------------------------ the tuning mazes
def test_narrow_opening_round_a_wall_end_is_taken():
    # a wall across the room leaves a 1.0 m opening at its south end; the goal is behind it
    spec = scene([box(6.0, 6.5, 0.3, 11.0)], (2.0, 6.0, 0.0), (10.0, 6.0))
    world, path, agent = drive(spec, steps=480)
    assert world.outcome == 'goal'
    assert path[:, 1].min() < 1.0                      # through the opening, not over the top


@pytest.mark.parametrize('name', ['spiral', 'narrows', 'rooms', 'comb', 'zigzag',
                                  'serpentine'])
def test_rule_base_is_complete_on_the_tuning_mazes(name):
    # Completeness (the leave rule with loop detection), not speed: with a 600 s episode every
    # episode of the rule base alone reaches the goal (at 120 s many time out: docs/results.md)
    from uhlm_ros.experiments.headless import run_headless, RunConfig
    path = os.path.join(os.path.dirname(__file__), 'worlds', name + '.yaml')
    rec, _ = run_headless(RunConfig(world=path, episodes=3, seed=7, learner='rules',
                                    sim={'episode_timeout': 600.0}))
    assert [e.outcome for e in rec.episodes] == ['goal'] * 3
