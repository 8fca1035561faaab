"""The episode map of ``rules: map`` (uhlm_ros/navigation/episode_map.py) on small constructed
scenes, and the map rule base on a dead end that fools the boundary rules' side choice."""
import math

import numpy as np
import pytest
from test_navigation_boundary import drive as boundary_drive

from sim_node.world import parse_world
from uhlm_ros.learners.rules import RulesLearner
from uhlm_ros.navigation.agent import Agent, AgentConfig, STOP
from uhlm_ros.navigation.boundary import BoundaryFollower, LEFT_SIDE, RIGHT_SIDE
from uhlm_ros.navigation.episode_map import _NEIGHBOURS as NEIGHBOURS, EpisodeMap, MapConfig
from uhlm_ros.navigation.features import target_geometry

RANGE_MAX = 6.0


def free_scan():
    return np.full(12, RANGE_MAX)


def planned(m, pose, goal, d=None):
    """(planned distance, planned bearing) of the map's virtual goal at ``pose``."""
    virtual = m.sense(free_scan() if d is None else d, RANGE_MAX, pose, goal)
    assert virtual is not None
    return target_geometry(pose, virtual)


def wall_points(x0, y0, x1, y1, step=0.05):
    n = int(math.ceil(math.hypot(x1 - x0, y1 - y0) / step)) + 1
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))


# ------------------------------------------------------------------ marking and inflation
def test_a_beam_end_point_is_marked_and_inflated():
    m = EpisodeMap(MapConfig(cell=0.1, inflation=0.3, clearance=0.6, join=0.0))
    pose, goal = (5.0, 5.0, 0.0), (9.0, 5.0)
    d = free_scan()
    d[6] = 2.0                                       # straight ahead: an obstacle at (7, 5)
    m.sense(d, RANGE_MAX, pose, goal)
    mark = m.cell_of(7.0 + 0.025, 5.0)
    assert m.hard[mark] and m.hard.sum() == 1        # one return, one mark
    lethal = m.lethal
    i, j = mark                                      # 0.1 m cells: inflation 3, clearance 6
    assert lethal[i, j + 3] and lethal[i - 3, j] and lethal[i + 2, j - 2]
    assert not lethal[i, j + 4] and not lethal[i + 3, j + 3]
    assert m.near_count[i, j + 5] > 0 and m.near_count[i - 6, j] > 0     # clearance zone
    assert m.near_count[i, j + 7] == 0 and m.near_count[i + 5, j + 5] == 0   # untouched
    assert not m.hard[m.cell_of(6.0, 5.0)]           # nothing marked along the beam
    # a sector with no return (range_max) marks nothing: only the one beam above did
    assert m.hard.sum() == 1


def test_neighbouring_returns_are_joined_by_a_soft_wall_a_later_beam_clears():
    m = EpisodeMap(MapConfig(cell=0.1, join=1.0))
    goal = (5.0, 9.0)
    d = free_scan()
    d[6], d[7] = 1.0, 1.0 / math.cos(math.pi / 6)    # a wall y = 6 seen at 0 and 30 degrees
    m.sense(d, RANGE_MAX, (5.0, 5.0, math.pi / 2), goal)
    between = m.cell_of(4.72, 6.02)                  # between the two end points (5, 6) and
    assert m.soft[between] and not m.hard[between]   # (4.42, 6): joined
    # a beam from elsewhere passes through the joined stretch: the guess is cleared there
    d2 = free_scan()
    m.sense(d2, RANGE_MAX, (4.72, 4.0, math.pi / 2), goal)
    assert not m.soft[between]
    assert m.hard[m.cell_of(5.0, 6.025)]             # beam end points are never cleared


# ------------------------------------------------------------------ planning
def test_unknown_cells_are_free_the_plan_is_the_straight_line():
    m = EpisodeMap()
    pose, goal = (2.0, 2.0, 0.0), (9.0, 6.0)
    distance, bearing = planned(m, pose, goal)
    straight, goal_bearing = target_geometry(pose, goal)
    # the octile metric of the grid: at most 8 % over the straight line, plus a cell or two
    assert straight - 0.3 < distance < 1.08 * straight + 0.3
    assert abs(bearing - goal_bearing) < math.radians(20.0)
    assert m.hard.sum() == 0 and m.no_path is False


def test_the_plan_goes_round_a_known_wall():
    m = EpisodeMap(MapConfig(cell=0.1))
    pose, goal = (2.0, 5.0, 0.0), (8.0, 5.0)
    # a wall across the way from y = 3 to y = 9: the short way round is its south end
    m.mark(wall_points(5.0, 3.0, 5.0, 9.0), pose, goal)
    distance, bearing = planned(m, pose, goal)
    assert bearing < -math.radians(15.0)             # toward the south end (right of heading)
    via_end = math.hypot(3.0, 2.3) * 2.0             # straight lines round the end, about
    assert via_end - 0.5 < distance < via_end + 1.5
    # the stored path never enters a lethal cell and ends at the goal
    cells = m.path
    assert not m.lethal.ravel()[cells[1:-1]].any()
    end = divmod(cells[-1], m.shape[1])
    assert m.field[end] == 0.0


def test_a_wall_first_seen_mid_way_changes_the_planned_bearing():
    m = EpisodeMap()
    pose, goal = (2.0, 5.0, 0.0), (10.0, 5.0)
    before_d, before_b = planned(m, pose, goal)
    assert abs(before_b) < math.radians(10.0)
    replans = m.replans
    # mid-way at (5, 5) heading east: a wall at x = 6 from y = 2 to y = 6.5 (returns on the
    # sectors ahead and on the right front), open to the north (left)
    mid = (5.0, 5.0, 0.0)
    d = free_scan()
    for k in (2, 3, 4, 5, 6, 7):
        a = -math.pi + k * math.pi / 6
        r = 1.0 / math.cos(a) if math.cos(a) > 0.1 else RANGE_MAX
        if 2.0 <= 5.0 + r * math.sin(a) <= 6.5:
            d[k] = r
    after_d, after_b = planned(m, mid, goal, d)
    assert m.replans > replans                       # the new wall cut the plan: replanned
    assert after_b > math.radians(20.0)              # round the wall's open (north) end
    assert after_d > target_geometry(mid, goal)[0] + 0.5


def test_no_path_gives_none_and_the_follower_falls_back_to_the_true_goal():
    cfg = MapConfig(margin=2.0, max_extent=8.0)
    m = EpisodeMap(cfg)
    pose, goal = (2.0, 2.0, 0.0), (6.0, 6.0)
    ring = np.concatenate([wall_points(5.0, 5.0, 7.0, 5.0), wall_points(7.0, 5.0, 7.0, 7.0),
                           wall_points(7.0, 7.0, 5.0, 7.0), wall_points(5.0, 7.0, 5.0, 5.0)])
    m.mark(ring, pose, goal)
    assert m.sense(free_scan(), RANGE_MAX, pose, goal) is None
    assert m.no_path
    f = BoundaryFollower()
    f.use_map(cfg)
    f.goal_map.mark(ring, pose, goal)
    assert f.sense_goal(free_scan(), RANGE_MAX, pose, goal) == goal
    assert f.map_fallbacks == 1 and not f.mapped
    # the boundary rules then act on the true goal exactly
    plain = BoundaryFollower()
    assert f.plan(free_scan(), pose, goal) == plain.plan(free_scan(), pose, goal)


def test_the_grid_grows_when_the_way_leaves_it():
    m = EpisodeMap(MapConfig(cell=0.2, margin=1.0, max_extent=40.0))
    pose, goal = (2.0, 5.0, 0.0), (4.0, 5.0)
    m.mark(wall_points(3.0, 1.0, 3.0, 9.0), pose, goal)      # longer than the first grid
    distance, _ = planned(m, pose, goal)
    assert distance > 8.0                            # round an end, 4 m away
    assert max(m.shape) * m.config.cell > 8.0        # the grid grew


def test_map_config_refuses_bad_values():
    for bad in (dict(cell=0.0), dict(cell=math.nan), dict(inflation=-1.0),
                dict(clearance=0.1, inflation=0.3), dict(margin=0.0), dict(lookahead=0.0),
                dict(max_extent=1.0, margin=3.0)):
        with pytest.raises(ValueError):
            MapConfig(**bad)


def test_map_parameters_reach_the_config():
    from uhlm_ros.params import agent_config, check_values, controller_params
    values = check_values(controller_params(), {'rules': 'map', 'map.cell': 0.2,
                                                'map.lookahead': 0.75})
    cfg = agent_config(values)
    assert cfg.rules == 'map' and cfg.map.cell == 0.2 and cfg.map.lookahead == 0.75
    agent = Agent(RulesLearner(), cfg)
    assert agent.follower.goal_map is not None and agent.follower.goal_map.config == cfg.map
    agent.config = agent_config(check_values(controller_params(), {'rules': 'boundary'}))
    assert agent.follower.goal_map is None           # boundary: the true goal again
    # the controller's default is the map rule base
    assert agent_config(check_values(controller_params(), {})).rules == 'map'


# ------------------------------------------------------------------ the map rule base
def scene(obstacles, start, goal, size=(12.0, 12.0)):
    return parse_world(dict(size=list(size), robot=dict(radius=0.2, start=list(start)),
                            goal=dict(position=list(goal), radius=0.5), obstacles=obstacles))


def drive(spec, config, steps=240):
    """One episode of the rule base alone (test_navigation_boundary's driver)."""
    return boundary_drive(spec, steps=steps, config=config)


# A long wall across the room, closed at the east by the arena wall, open at its west end; the
# goal is behind it a little east of north, so the boundary rules' side at the hit (toward the
# goal's bearing) sends the robot east into the dead end (test_boundary_search uses it too).
LONG_WALL = [dict(type='box', center=[7.75, 5.0], size=[8.5, 0.3])]


def test_map_rules_get_out_of_a_dead_end_that_fools_the_boundary_side_choice():
    spec = scene(LONG_WALL, (6.0, 3.0, math.pi / 2), (7.0, 9.0))
    boundary, b_path, _ = drive(spec, AgentConfig(rules='boundary'))
    world, path, agent = drive(spec, AgentConfig(rules='map'))
    assert b_path[:, 0].max() > 9.0                  # the boundary rules went east first
    assert world.outcome == 'goal'
    assert world.steps < boundary.steps or boundary.outcome != 'goal'
    k = int(np.argmax(path[:, 1] > 5.3))             # before it got north of the wall
    assert path[:k, 0].max() < 9.0                   # ... it never went far east
    assert agent.follower.goal_map.replans >= 2      # the wall changed the plan


def test_the_map_is_reset_at_a_new_episode():
    """The map alone (no map memory, which would start the next map from these marks)."""
    spec = scene(LONG_WALL, (6.0, 3.0, math.pi / 2), (7.0, 9.0))
    world, _, agent = drive(spec, AgentConfig(rules='map', map=MapConfig(memory=False)),
                            steps=20)
    m = agent.follower.goal_map
    assert m.hard.sum() > 0 and m.replans > 0
    agent.end_episode()
    assert m.shape is None and m.replans == 0 and m.field is None and not m._hard_points
    # the next episode starts on an empty map: its first plan is the straight line
    meta = (world.angle_min, world.angle_increment, world.range_min, world.range_max)
    agent.decide(0, np.full(12, np.inf), *meta, (1.0, 1.0, 0.0), (5.0, 1.0))
    assert m.hard.sum() == 0 and m.replans == 1


@pytest.mark.parametrize('ranges', [
    [math.nan] * 6 + [math.inf] * 6,
    [math.nan] * 11 + [1.0],
    [math.inf] * 12,
    [-math.inf, 1.0] * 6,
])
def test_bad_ranges_give_a_safe_action(ranges):
    agent = Agent(RulesLearner(), AgentConfig(rules='map'))
    d = agent.decide(0, ranges, -math.pi, math.pi / 6, 0.0, RANGE_MAX, (2.0, 2.0, 0.0),
                     (8.0, 8.0))
    assert math.isfinite(d.linear) and math.isfinite(d.angular)
    m = agent.follower.goal_map
    if m.shape is not None:
        assert not np.isnan(m.field).any() if m.field is not None else True


def test_a_pose_outside_the_arena_gives_a_safe_action_and_keeps_the_map():
    agent = Agent(RulesLearner(), AgentConfig(rules='map'))
    meta = (-math.pi, math.pi / 6, 0.0, RANGE_MAX)
    scan = [RANGE_MAX] * 12
    scan[6] = 1.0
    agent.decide(0, scan, *meta, (2.0, 2.0, 0.0), (8.0, 8.0))
    m = agent.follower.goal_map
    marks = m.hard.sum()
    for k, pose in enumerate([(1e5, 1e5, 0.0), (-3e7, 2.0, 1.0), (1e300, 0.0, 0.0)]):
        d = agent.decide(k + 1, scan, *meta, pose, (8.0, 8.0))
        assert d.mode != STOP and math.isfinite(d.linear) and math.isfinite(d.angular)
        assert agent.follower.mapped is False        # no plan there: the boundary fallback
    assert m.hard.sum() == marks                     # nothing lost, nothing marked off-grid
    # back in the arena the plan is used again
    agent.decide(9, scan, *meta, (2.0, 2.5, 0.0), (8.0, 8.0))
    assert agent.follower.mapped


def test_map_side_at_a_hit_follows_the_plan():
    assert BoundaryFollower.map_side(math.radians(40.0)) == RIGHT_SIDE     # way on the left
    assert BoundaryFollower.map_side(-math.radians(40.0)) == LEFT_SIDE
    assert BoundaryFollower.map_side(0.0) == 0 and BoundaryFollower.map_side(math.pi) == 0


# ------------------------------------------------------------------ two planner faults
def test_a_descent_into_a_cell_marked_off_the_stored_path_replans():
    """The stored path is the one planned from the first pose; a wall marked later beside it
    (not on it) but across the robot's own descent from elsewhere must trigger a replan, not
    leave a plan that points through the wall (tuning maze 3: a go / follow cycle)."""
    m = EpisodeMap(MapConfig(cell=0.1))
    goal = (8.0, 5.0)
    planned(m, (2.0, 5.0, 0.0), goal)               # open map: the path is the line y = 5
    replans = m.replans
    # a wall x = 5 from y = 5.8 to the grid's edge: off the stored path (the grid spans
    # y 2..8 here), across the robot's next metre from (4.2, 7)
    m.mark(wall_points(5.0, 5.8, 5.0, 8.5), (2.0, 5.0, 0.0), goal)
    assert m.replans == replans and not m.stale      # the stored path does not touch it
    pose = (4.2, 7.0, 0.0)
    direct = target_geometry(pose, goal)[1]          # -28 degrees: through the wall
    _, bearing = planned(m, pose, goal)
    assert m.replans > replans                       # the descent crossed it: replanned
    assert bearing < direct - math.radians(15.0)     # round its south end
    i, j = m.cell_of(pose[0], pose[1])
    look = int(math.ceil(m.config.lookahead / m.config.cell))
    assert not m.lethal.ravel()[m.descend(i, j, 4 * look)[1:]].any()


def test_the_start_cell_beside_a_wall_is_never_taken_across_it():
    """The robot stands within the inflation of a thin wall whose marks have a one-cell gap;
    the best cell within 2 cells is on the far side (nearer the goal): it must not be taken."""
    m = EpisodeMap(MapConfig(cell=0.25, inflation=0.3, clearance=0.6))
    goal, first = (3.0, 5.0), (8.0, 5.0, 0.0)
    m.sense(free_scan(), RANGE_MAX, first, goal)
    gap_row, col = m.cell_of(5.1, 5.1)
    wall = [p for p in wall_points(5.1, 2.1, 5.1, 7.9) if m.cell_of(*p)[0] != gap_row]
    m.mark(wall, first, goal)
    x, y = m.centre(gap_row + 1, col + 1)            # east of the wall, beside the gap
    assert m.lethal[gap_row + 1, col + 1]            # the robot's own cell is lethal
    assert not m.lethal[gap_row, col - 1]            # the far side of the gap is free
    virtual = m.sense(free_scan(), RANGE_MAX, (x, y, 0.0), goal)
    assert virtual is not None
    start = m._start_cell(gap_row + 1, col + 1)
    assert start[1] > col                            # on the robot's side of the wall
    angle = math.atan2(virtual[1] - y, virtual[0] - x)
    assert abs(abs(angle) - math.pi) > math.radians(45.0)    # not west, through the wall


def _reference_field(m):
    """D[a] = min_n (D[n] + |a - n| w[a]) by plain Bellman-Ford sweeps over the whole grid
    until nothing improves (slow, obviously right): the oracle for the compiled Dijkstra."""
    gi, gj = m.goal_cell
    w = m.weights()
    w[gi, gj] = 1.0
    ny, nx = m.shape
    d = np.full(m.shape, 1e12)
    d[gi, gj] = 0.0
    while True:
        before = d.copy()
        for di, dj, ln in NEIGHBOURS:
            # a = (i, j) entered from n = (i - di, j - dj)
            a = (slice(max(di, 0), ny + min(di, 0)), slice(max(dj, 0), nx + min(dj, 0)))
            n = (slice(max(-di, 0), ny + min(-di, 0)), slice(max(-dj, 0), nx + min(-dj, 0)))
            d[a] = np.minimum(d[a], d[n] + ln * w[a])
        if np.array_equal(d, before):
            return np.where(np.isfinite(d), d, 1e12)


def _reference_descent(m, i, j, limit):
    """descend() cell by cell: the least D[n] + |a - n| w[a] over the 8 neighbours on the grid
    (the first of them on a tie), while that lowers D."""
    ny, nx = m.shape
    out = [(i, j)]
    for _ in range(limit):
        if m.field[i, j] <= 0.0:
            break
        wc = m._w[i, j] if np.isfinite(m._w[i, j]) else 1.0
        best = None
        for di, dj, ln in NEIGHBOURS:
            a, b = i + di, j + dj
            if 0 <= a < ny and 0 <= b < nx:
                score = m.field[a, b] + ln * wc
                if best is None or score < best[0]:
                    best = (score, a, b)
        if m.field[best[1], best[2]] >= m.field[i, j]:
            break
        i, j = best[1], best[2]
        out.append((i, j))
    return [a * nx + b for a, b in out]


def test_the_field_and_descent_match_a_plain_recompute_as_marks_are_added_one_by_one():
    """Constructed scenes: random marks added one at a time; after each, the planner's field
    is the plain Bellman-Ford field (within rounding) and every descent the cell-by-cell one."""
    rng = np.random.default_rng(7)
    for scene in range(6):
        size = float(rng.uniform(3.0, 9.0))
        goal = (size, 0.6 * size)
        m = EpisodeMap(MapConfig())
        m.mark(np.empty((0, 2)), (0.5, 0.5, 0.0), goal)
        for k in range(12):
            m.mark(rng.uniform(0.0, size, size=(1, 2)), (0.5, 0.5, 0.0), goal)
            m._plan()
            ref = _reference_field(m)
            reach = ref < 1e12
            assert ((m.field < 1e12) == reach).all(), (scene, k)
            assert np.allclose(m.field[reach], ref[reach], rtol=0, atol=1e-9), (scene, k)
            for _ in range(10):
                i, j = int(rng.integers(0, m.shape[0])), int(rng.integers(0, m.shape[1]))
                assert m.descend(i, j, 100) == _reference_descent(m, i, j, 100), (scene, k)


def test_the_kept_edge_costs_give_the_field_of_a_fresh_plan_bit_for_bit():
    """The planner keeps its graph and edge costs between plans and recomputes only the edges
    into cells whose weight changed: after hard marks, soft marks, cleared soft marks and a
    moved goal, its costs and its field are, bit for bit, those computed afresh from every
    cell's weight."""
    rng = np.random.default_rng(11)
    pose = (0.5, 0.5, 0.0)
    for scene in range(4):
        m = EpisodeMap(MapConfig())
        m.mark(np.empty((0, 2)), pose, (8.0, 5.0))
        for k in range(15):
            step = k % 4
            if step == 0:
                m.mark(rng.uniform(0.0, 8.0, size=(3, 2)), pose, m.goal)
            elif step == 1:
                m._mark(rng.uniform(0.0, 8.0, size=(6, 2)), hard=False)
            elif step == 2:
                soft = np.flatnonzero(m.soft.ravel() & ~m.hard.ravel())
                assert m._clear_soft(soft[:3]) == (soft.size > 0)
            else:
                m.goal = tuple(float(v) for v in rng.uniform(1.0, 7.0, size=2))
            m._plan()
            kept, field = m._costs.data.copy(), m.field.copy()
            _, dst, length, _ = m._graph
            assert np.array_equal(kept, length * m._w.ravel()[dst]), (scene, k)
            m._costs = None                 # a plan from scratch: every cost computed again
            m.compute_field()
            assert np.array_equal(m.field, field), (scene, k)


def test_a_bounded_replan_answers_as_the_whole_grid_plan_does():
    """A walk through constructed scenes of random walls, sensed with a dozen noisy beams: a
    map whose replans stop Dijkstra at the bound gives the same virtual goal at every step,
    the same replans and the same planned distances as one that plans over the whole grid;
    below the bound its field is the whole grid's bit for bit, and past it a read completes
    it (so the comparison is of a bounded plan, not of two whole ones)."""
    rng = np.random.default_rng(5)
    bounded_plans = completions = 0
    for scene in range(4):
        walls = rng.uniform(1.0, 9.0, size=(5, 2, 2))      # 5 segments (x0, y0), (x1, y1)
        maps = EpisodeMap(MapConfig()), EpisodeMap(MapConfig())
        maps[1].bounded = False
        goal = (9.5, 9.5)
        x, y, yaw = 0.5, 0.5, 0.0
        for step in range(150):
            d = np.full(12, 3.5)
            for k in range(12):             # the nearest wall along each beam, within 3.5 m
                a = yaw - math.pi + k * math.pi / 6.0
                ux, uy = math.cos(a), math.sin(a)
                for (x0, y0), (x1, y1) in walls:
                    ex, ey = x1 - x0, y1 - y0
                    den = ux * ey - uy * ex
                    if abs(den) < 1e-9:
                        continue
                    t = ((x0 - x) * ey - (y0 - y) * ex) / den
                    s = ((x0 - x) * uy - (y0 - y) * ux) / den
                    if 0.0 < t < d[k] and 0.0 <= s <= 1.0:
                        d[k] = t
            pose = (x, y, yaw)
            answers = [m.sense(d, 3.5, pose, goal) for m in maps]
            assert answers[0] == answers[1], (scene, step)
            assert maps[0].replans == maps[1].replans, (scene, step)
            a, b = maps
            if a.field is not None and b.field is not None:
                bounded_plans += a._bound < math.inf
                below = a.field < 1e12
                assert np.array_equal(a.field[below], b.field[below]), (scene, step)
                if a._bound < math.inf and (~below & (b.field < 1e12)).any():
                    far = np.argwhere(~below & (b.field < 1e12))[0]
                    point = a.centre(*far)
                    assert a.planned_distance(point) == b.planned_distance(point)
                    completions += 1
                    assert a._bound == math.inf and np.array_equal(a.field, b.field)
            # a random walk that drifts to the goal and backs off from near walls
            yaw = math.atan2(goal[1] - y, goal[0] - x) + float(rng.normal(0.0, 1.2))
            if min(d[5:8]) > 0.4:
                x = float(np.clip(x + 0.15 * math.cos(yaw), 0.2, 9.8))
                y = float(np.clip(y + 0.15 * math.sin(yaw), 0.2, 9.8))
    assert bounded_plans > 50 and completions > 5, (bounded_plans, completions)
