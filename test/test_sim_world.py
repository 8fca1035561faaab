"""sim_node.world: ray distances, kinematics, no tunnelling, episodes, determinism (no rclpy)."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from sim_node.world import parse_world, StepResult, World

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make_spec(obstacles=(), start=(5.0, 10.0, 0.0), jitter=(0.0, 0.0, 0.0), goal=(18.0, 18.0),
              goal_radius=0.5, size=(20.0, 20.0), radius=0.2):
    return parse_world({
        'name': 'test', 'size': list(size),
        'robot': {'radius': radius, 'start': list(start), 'start_jitter': list(jitter)},
        'goal': {'position': list(goal), 'radius': goal_radius},
        'obstacles': list(obstacles)})


MIXED = [
    {'type': 'circle', 'center': [10.0, 10.0], 'radius': 2.0},
    {'type': 'box', 'center': [4.0, 15.0], 'size': [1.5, 3.0], 'angle': 0.4},
    {'type': 'polygon', 'points': [[13.0, 3.0], [16.0, 3.5], [14.0, 6.0]]},
]


# ------------------------------------------------------------------ analytic reference rays
def ray_circle(p, u, c, r):
    f = (p[0] - c[0], p[1] - c[1])
    b = f[0] * u[0] + f[1] * u[1]
    disc = b * b - (f[0] ** 2 + f[1] ** 2 - r * r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def ray_segment(p, u, a, b):
    ex, ey = b[0] - a[0], b[1] - a[1]
    den = u[0] * ey - u[1] * ex
    if abs(den) < 1e-15:
        return math.inf
    wx, wy = a[0] - p[0], a[1] - p[1]
    t = (wx * ey - wy * ex) / den
    s = (wx * u[1] - wy * u[0]) / den
    return t if t >= 0 and 0 <= s <= 1 else math.inf


def reference_ranges(spec, pose, n, range_max):
    x, y, yaw = pose
    w, h = spec.size
    walls = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]
    out = []
    for i in range(n):
        a = yaw - math.pi + i * 2 * math.pi / n
        u = (math.cos(a), math.sin(a))
        best = min(ray_segment((x, y), u, s0, s1) for s0, s1 in walls)
        for obs in spec.obstacles:
            if hasattr(obs, 'radius'):
                best = min(best, ray_circle((x, y), u, obs.center, obs.radius))
            else:
                v = obs.vertices()
                best = min([best] + [ray_segment((x, y), u, v[k], v[(k + 1) % len(v)])
                                     for k in range(len(v))])
        out.append(best if best <= range_max else math.inf)
    return np.array(out)


def free_poses(world, count, seed=1):
    rng = np.random.default_rng(seed)
    w, h = world.spec.size
    poses = []
    while len(poses) < count:
        x, y = rng.uniform(0.3, w - 0.3), rng.uniform(0.3, h - 0.3)
        if world.clearance((x, y)) > world.spec.robot_radius + 0.01:
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    return poses


@pytest.mark.parametrize('range_max', [40.0, 3.0])
def test_scan_matches_analytic_geometry(range_max):
    spec = make_spec(MIXED)
    world = World(spec, range_max=range_max)
    for pose in free_poses(world, 60):
        world._set_pose(*pose)
        got = world.scan()
        want = reference_ranges(spec, pose, 12, range_max)
        assert got.shape == (12,) and got.dtype == np.float64
        assert not np.isnan(got).any()
        np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=0, atol=1e-9)


def test_beam_layout_and_known_distances():
    world = World(make_spec([{'type': 'circle', 'center': [10.0, 10.0], 'radius': 2.0}]),
                  range_max=30.0)
    assert world.angle_min == -math.pi
    assert world.angle_increment == pytest.approx(2 * math.pi / 12)
    assert world.angle_max == pytest.approx(-math.pi + 11 * 2 * math.pi / 12)
    world.reset()                           # start (5, 10) facing +x, no jitter
    r = world.scan()
    assert r[6] == pytest.approx(3.0, abs=1e-12)   # beam 6 straight ahead: circle at 8.0
    assert r[0] == pytest.approx(5.0, abs=1e-12)   # straight behind: wall x = 0
    assert r[3] == pytest.approx(10.0, abs=1e-12)  # -90 deg (right): wall y = 0
    assert r[9] == pytest.approx(10.0, abs=1e-12)  # +90 deg (left): wall y = 20
    # the robot's own disc (radius 0.2) never shows up
    assert r.min() > 1.0


def test_scan_rep117_inf_and_range_min():
    world = World(make_spec(start=(10.0, 10.0, 0.0)), range_max=6.0)
    world.reset()
    assert np.isposinf(world.scan()).all()      # walls are 10 m away: no return
    near = World(make_spec(start=(0.4, 10.0, 0.0)), range_max=6.0, range_min=0.5)
    near.reset()
    r = near.scan()
    assert r[0] == -math.inf                    # wall 0.4 m behind < range_min: REP 117 -inf
    assert not np.isnan(r).any()


def test_scan_noise_is_seeded_and_clipped():
    spec = make_spec(MIXED, start=(10.0, 5.0, 0.3))
    scans = []
    for _ in range(2):
        world = World(spec, seed=4, noise_std=0.2, range_max=5.0)
        world.reset()
        scans.append(np.array([world.scan() for _ in range(200)]))
    np.testing.assert_array_equal(scans[0], scans[1])
    clean = World(spec, range_max=5.0)
    clean.reset()
    truth = clean.scan()
    s = scans[0]
    fin = np.isfinite(truth)
    assert np.isinf(s[:, ~fin]).all()           # no return stays +inf under noise
    assert (s[:, fin] >= 0.0).all() and (s[:, fin] <= 5.0).all()
    assert abs(float(np.mean(s[:, fin] - truth[fin]))) < 0.05
    assert 0.1 < float(np.std(s[:, fin] - truth[fin])) < 0.25


# ------------------------------------------------------------------ kinematics
def test_straight_line():
    world = World(make_spec())
    world.reset()
    res = world.step(1.0, 0.0)
    assert isinstance(res, StepResult)
    assert res.pose == (5.5, 10.0, 0.0)
    assert res.time == 0.5 and res.steps == 1 and not res.collided and not res.done
    for _ in range(3):
        res = world.step(1.0, 0.0)
    assert res.pose[0] == pytest.approx(7.0, abs=1e-12)
    assert world.velocity == (1.0, 0.0)
    assert world.path_length == pytest.approx(2.0)


def test_in_place_turn_and_half_turn_in_one_period():
    world = World(make_spec())
    world.reset()
    res = world.step(0.0, math.pi / 2)
    assert res.pose[:2] == (5.0, 10.0)
    assert res.pose[2] == pytest.approx(math.pi / 4)
    world.step(0.0, -math.pi / 2)
    res = world.step(0.0, 2 * math.pi)           # max_angular: 180 degrees in 0.5 s
    assert abs(res.pose[2]) == pytest.approx(math.pi)
    for _ in range(3):
        res = world.step(0.0, 2 * math.pi)
    assert -math.pi <= res.pose[2] <= math.pi      # yaw stays wrapped


def test_arc_follows_exact_unicycle():
    world = World(make_spec(start=(5.0, 5.0, 0.0)))
    world.reset()
    res = world.step(1.0, 1.0)                    # radius 1 m arc for 0.5 s
    assert res.pose[0] == pytest.approx(5.0 + math.sin(0.5), abs=1e-12)
    assert res.pose[1] == pytest.approx(5.0 + 1 - math.cos(0.5), abs=1e-12)
    assert res.pose[2] == pytest.approx(0.5, abs=1e-12)


def test_velocity_limits_clamp():
    world = World(make_spec(), max_linear=0.8, max_angular=1.0)
    world.reset()
    res = world.step(5.0, 100.0)
    assert res.clamped and not res.invalid_command
    assert world.command == (0.8, 1.0)
    assert res.pose[2] == pytest.approx(0.5)
    res = world.step(-5.0, 0.0)                   # reverse is allowed, clamped too
    assert world.command == (-0.8, 0.0) and world.velocity[0] == pytest.approx(-0.8)


@pytest.mark.parametrize('cmd', [(math.nan, 0.0), (0.5, math.inf), (-math.inf, math.nan),
                                 ('fast', 0.0), (None, 1.0)])
def test_invalid_command_is_zero_and_flagged(cmd):
    world = World(make_spec())
    world.reset()
    res = world.step(*cmd)
    assert res.invalid_command
    assert res.pose == (5.0, 10.0, 0.0)
    assert world.command == (0.0, 0.0)
    assert all(math.isfinite(v) for v in res.pose)


# ------------------------------------------------------------------ collisions, no tunnelling
@pytest.mark.parametrize('obstacle', [
    {'type': 'box', 'center': [10.0, 10.0], 'size': [0.01, 6.0]},
    {'type': 'polygon', 'points': [[10.0, 7.0], [10.005, 7.0], [10.005, 13.0]]},
    {'type': 'circle', 'center': [10.0, 10.0], 'radius': 0.01},
])
@pytest.mark.parametrize('substeps', [1, 10])
def test_no_tunnelling_through_thin_obstacle_at_max_speed(obstacle, substeps):
    world = World(make_spec([obstacle]), max_linear=1000.0, substeps=substeps)
    world.reset()
    for _ in range(5):
        res = world.step(1000.0, 0.0)             # 500 m per control period
        assert res.pose[0] < 10.0 - 0.19          # still on the near side, disc not inside
        assert world.clearance(res.pose[:2]) >= 0.2
    assert res.collided and world.collisions == 5
    assert res.contact is not None and res.contact[0] == pytest.approx(10.0, abs=0.02)
    gap = world.clearance(res.pose[:2]) - 0.2     # stopped touching, a skin away
    assert 0.0 < gap < 1e-3
    res = world.step(-1.0, 0.0)                   # and it can back away
    assert not res.collided and res.pose[0] < 9.8 - 0.4


def test_walls_hold_at_any_speed_and_direction():
    world = World(make_spec(MIXED, start=(10.0, 15.0, 0.0)), max_linear=1000.0,
                  max_angular=1000.0, substeps=3)
    world.reset()
    rng = np.random.default_rng(2)
    r = world.spec.robot_radius
    for v, w in zip(rng.uniform(-1000, 1000, 300), rng.uniform(-50, 50, 300)):
        res = world.step(float(v), float(w))
        if res.done:
            world.reset()
        x, y, _ = res.pose
        assert r <= x <= 20.0 - r and r <= y <= 20.0 - r
        assert world.clearance((x, y)) >= r
    assert world.collisions > 0


def test_random_driving_in_clutter_never_overlaps():
    world = World('cluttered', seed=3)
    world.reset()
    rng = np.random.default_rng(5)
    r = world.spec.robot_radius
    hits = 0
    for _ in range(1500):
        res = world.step(float(rng.uniform(-1, 1)), float(rng.uniform(-6.3, 6.3)))
        assert world.clearance(res.pose[:2]) >= r
        hits += res.collided
        if res.done:
            world.reset()
    assert hits > 0


# ------------------------------------------------------------------ episodes
def test_goal_ends_episode():
    world = World(make_spec(start=(5.0, 10.0, 0.0), goal=(8.0, 10.0), goal_radius=0.5))
    world.reset()
    outcomes = [world.step(1.0, 0.0) for _ in range(5)]
    last = outcomes[-1]
    assert [o.done for o in outcomes] == [False, False, False, False, True]
    assert last.outcome == 'goal' and world.outcome == 'goal'
    assert last.pose[0] == pytest.approx(7.5, abs=1e-9)   # stopped where it entered the goal
    with pytest.raises(RuntimeError):
        world.step(1.0, 0.0)


def test_goal_crossed_mid_step_counts():
    world = World(make_spec(start=(5.0, 10.0, 0.0), goal=(7.0, 10.0), goal_radius=0.3),
                  max_linear=10.0)
    world.reset()
    res = world.step(10.0, 0.0)                     # 5 m in one step, right through the goal
    assert res.outcome == 'goal' and res.pose[0] == pytest.approx(6.7)


def test_timeout_ends_episode():
    world = World(make_spec(), episode_timeout=2.0, control_period=0.5)
    world.reset()
    res = [world.step(0.0, 0.0) for _ in range(4)]
    assert [r.done for r in res] == [False, False, False, True]
    assert res[-1].outcome == 'timeout' and res[-1].steps == 4


def test_collision_ends_episode_only_when_asked():
    obstacle = [{'type': 'circle', 'center': [7.0, 10.0], 'radius': 1.0}]
    world = World(make_spec(obstacle), stop_on_collision=True)
    world.reset()
    res = [world.step(1.0, 0.0) for _ in range(2)]      # surface at x = 6, disc hits at 5.8
    assert not res[0].collided and not res[0].done
    assert res[-1].collided and res[-1].done and res[-1].outcome == 'collision'
    assert world.collisions == 1
    soft = World(make_spec(obstacle))
    soft.reset()
    res = [soft.step(1.0, 0.0) for _ in range(6)]
    assert res[-1].collided and not res[-1].done and soft.collisions == 5


def test_reset_jitter_episode_counter_and_time():
    spec = make_spec(MIXED, start=(6.0, 6.0, 0.0), jitter=(2.0, 2.0, math.pi))
    world = World(spec, seed=11)
    space = world.space
    assert world.episode == -1 and world.done
    with pytest.raises(RuntimeError):
        world.step(0.0, 0.0)
    starts = []
    for ep in range(30):
        pose = world.reset()
        assert world.episode == ep and world.steps == 0 and world.collisions == 0
        assert abs(pose[0] - 6.0) <= 2.0 and abs(pose[1] - 6.0) <= 2.0
        assert world.clearance(pose[:2]) > 0.2
        starts.append(pose)
        world.step(0.5, 0.0)
    assert world.space is space                    # reset never rebuilds the space
    assert len(set(starts)) == 30
    assert world.time == pytest.approx(30 * 0.5 + 29 * 0.5)  # resets after the first take a tick
    other = World(spec, seed=12)
    assert other.reset() != starts[0]
    world.restart()
    assert world.episode == -1 and world.reset() == starts[0]


def test_constructor_validates_arguments():
    spec = make_spec()
    bad = [dict(n_beams=0), dict(n_beams=2.5), dict(range_max=-1.0), dict(range_max=math.nan),
           dict(range_min=7.0), dict(noise_std=-0.1), dict(control_period=0.0),
           dict(substeps=0), dict(max_linear=math.inf), dict(max_angular=-1.0),
           dict(episode_timeout=0.1), dict(seed=True), dict(seed=-1),
           dict(stop_on_collision='yes')]
    for kwargs in bad:
        with pytest.raises(ValueError):
            World(spec, **kwargs)
    with pytest.raises(ValueError):
        World(42)


def test_line_of_sight_and_clearance():
    world = World(make_spec(MIXED))
    assert not world.line_of_sight((5.0, 10.0), (15.0, 10.0))   # through the circle
    assert world.line_of_sight((5.0, 5.0), (9.0, 5.0))
    assert not world.line_of_sight((10.0, 10.0), (1.0, 1.0))    # starts inside the circle
    assert not world.line_of_sight((5.0, 5.0), (25.0, 5.0))     # leaves the arena
    assert world.clearance((5.0, 10.0)) == pytest.approx(3.0)
    assert world.clearance((10.0, 10.0)) == pytest.approx(-2.0)


def test_set_goal():
    world = World(make_spec(MIXED))
    world.set_goal(3.0, 3.0, 1.0)
    assert world.goal == (3.0, 3.0) and world.goal_radius == 1.0
    for args in [(10.0, 10.0), (25.0, 3.0), (math.nan, 1.0)]:
        with pytest.raises(ValueError):
            world.set_goal(*args)


# ------------------------------------------------------------------ determinism
TRAJECTORY_SCRIPT = r'''
import hashlib, sys
import numpy as np
from sim_node.world import World
world = World(sys.argv[1], seed=int(sys.argv[2]), noise_std=0.05)
rng = np.random.default_rng(99)
h = hashlib.sha256()
world.reset()
for v, w in zip(rng.uniform(-1, 1, 600), rng.uniform(-6.3, 6.3, 600)):
    res = world.step(float(v), float(w))
    h.update(np.array(res.pose + (res.time,)).tobytes())
    h.update(world.scan().tobytes())
    if res.done:
        world.reset()
print(h.hexdigest())
'''


def trajectory_hash(name, seed):
    return subprocess.run([sys.executable, '-c', TRAJECTORY_SCRIPT, name, str(seed)],
                          check=True, capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=ROOT)).stdout.strip()


def test_deterministic_bit_identical_across_runs():
    ns = {}
    exec(compile(TRAJECTORY_SCRIPT.replace('sys.argv[1]', "'multi_obstacle'")
                 .replace('int(sys.argv[2])', '7').replace('print(h.hexdigest())',
                                                           'digest = h.hexdigest()'),
                 'traj', 'exec'), ns)
    assert ns['digest'] == trajectory_hash('multi_obstacle', 7)
    assert ns['digest'] != trajectory_hash('multi_obstacle', 8)


def test_core_imports_no_rclpy():
    code = ('import sys, sim_node.world, sim_node.geometry, sim_node.worldfile, '
            'sim_node.plotting; assert "rclpy" not in sys.modules, "rclpy imported"')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=ROOT,
                   env=dict(os.environ, PYTHONPATH=ROOT))
