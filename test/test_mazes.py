"""The maze generator (uhlm_ros.experiments.mazes): valid world files, deterministic by seed,
every cell reachable, start and goal free and connected in the geometry itself."""
from collections import deque
import math

import numpy as np
import pytest

from sim_node.worldfile import load_world
from uhlm_ros.experiments import mazes

SEEDS = (0, 7, 19, 1000, 1013)


def free_grid(spec, clearance, step=0.1):
    """Occupancy of the arena at ``step`` resolution: True where a disc of ``clearance`` fits
    (axis-aligned boxes only, which is what the generator writes)."""
    w, h = spec.size
    xs = np.arange(step / 2.0, w, step)
    ys = np.arange(step / 2.0, h, step)
    gx, gy = np.meshgrid(xs, ys)
    free = (gx > clearance) & (gx < w - clearance) & (gy > clearance) & (gy < h - clearance)
    for b in spec.obstacles:
        assert abs(b.angle) < 1e-12
        (cx, cy), (bw, bh) = b.center, b.size
        free &= ~((abs(gx - cx) < bw / 2.0 + clearance) & (abs(gy - cy) < bh / 2.0 + clearance))
    return free, step


def geometric_reach(free, step, a, b):
    """True when grid cell of point ``b`` is reachable from that of ``a`` (4-connected)."""
    ia = (int(a[1] / step), int(a[0] / step))
    ib = (int(b[1] / step), int(b[0] / step))
    assert free[ia] and free[ib]
    seen = np.zeros_like(free)
    seen[ia] = True
    queue = deque([ia])
    while queue:
        r, c = queue.popleft()
        if (r, c) == ib:
            return True
        for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1] and free[n] and \
                    not seen[n]:
                seen[n] = True
                queue.append(n)
    return False


@pytest.mark.parametrize('seed', SEEDS)
def test_generated_maze_is_a_valid_world_with_a_way_through(seed, tmp_path):
    path = mazes.write(seed, str(tmp_path))
    spec = load_world(path)      # the shipped validator: raises WorldError when invalid
    world, info = mazes.generate(seed)
    assert spec.size == (12.0, 12.0) and len(spec.obstacles) >= 3
    # every cell reachable over the open edges (a grid BFS), and goal far from the start
    dist = mazes.bfs(info['start_cell'], 4, 4, info['open_edges'])
    assert len(dist) == 16
    assert dist[info['goal_cell']] == max(dist.values()) >= 3
    # start and goal free for the robot, and joined in the geometry (robot radius + margin)
    free, step = free_grid(spec, spec.robot_radius + 0.05)
    assert geometric_reach(free, step, spec.start[:2], spec.goal)
    jx, jy, _ = spec.start_jitter
    for sx in (-jx, jx):
        for sy in (-jy, jy):
            corner = (spec.start[0] + sx, spec.start[1] + sy)
            assert free[int(corner[1] / step), int(corner[0] / step)]


def test_perfect_maze_is_a_spanning_tree_and_loops_add_cycles():
    for seed in range(5):
        _, info = mazes.generate(seed, rows=5, cols=6, loops=0)
        assert len(info['open_edges']) == 5 * 6 - 1          # a tree on 30 cells
        assert len(mazes.bfs((0, 0), 5, 6, info['open_edges'])) == 30
        _, info = mazes.generate(seed, rows=5, cols=6, loops=3)
        assert len(info['open_edges']) == 5 * 6 - 1 + 3


def test_same_seed_same_file_other_seed_other_maze(tmp_path):
    a = mazes.write(3, str(tmp_path / 'a'))
    b = mazes.write(3, str(tmp_path / 'b'))
    c = mazes.write(4, str(tmp_path / 'c'))
    text = [open(p).read() for p in (a, b, c)]
    assert text[0] == text[1]
    assert text[0].split('\n', 2)[2] != text[2].split('\n', 2)[2]


def test_tuning_and_held_out_seeds_are_disjoint():
    assert not set(mazes.TUNING_SEEDS) & set(mazes.HELD_OUT_SEEDS)


def test_cli_writes_a_set_and_refuses_bad_sizes(tmp_path, capsys):
    assert mazes.main(['--seeds', '0-2', '--out', str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        'maze_gen_0.yaml', 'maze_gen_1.yaml', 'maze_gen_2.yaml']
    assert mazes.main(['--seed', '1', '--cell-size', '0.5', '--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('mazes: cell_size') and '\n' not in err


def test_goal_distance_along_the_maze_exceeds_the_straight_line():
    world, info = mazes.generate(11)
    s, g = world['robot']['start'], world['goal']['position']
    straight = math.hypot(g[0] - s[0], g[1] - s[1])
    assert info['path_cells'] * info['cell_size'] >= straight - 1e-9
