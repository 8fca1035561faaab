"""Generated mazes: seeded grid mazes written as world files of the shipped schema.

    python -m uhlm_ros.experiments.mazes --seed K [--cells R C] [--cell-size S] [--loops N]
                                         --out DIR
    python -m uhlm_ros.experiments.mazes --seeds 0-19 --out DIR      # a whole set

Pure (numpy, PyYAML; no rclpy, no pymunk). A maze is an R x C grid of square cells of side S
metres inside the arena's walls. A randomised depth-first search (a recursive backtracker,
written with an explicit stack) carves a *perfect* maze: a spanning tree of the cells, so every
cell is reachable and there is exactly one way between two cells, with many dead-end pockets.
``loops`` interior walls are then removed at random (each opens a cycle). Every remaining wall
between two cells is a box of ``wall`` thickness, collinear neighbours merged into one box. The
start is the centre of a corner cell (chosen by the seed), the goal the centre of a cell
farthest from it along the maze (a breadth-first search over the open edges), ties broken by
the seed. Everything is a function of the arguments: the same seed writes the same file.

Sets (docs/results.md): seeds 0-19 are the **tuning set** the rule
base is designed on; seeds 1000-1019 are the **generated held-out set**, measured only at the
end. The defaults (4 x 4 cells of 3 m: a 12 m x 12 m arena, corridors 2.7 m wide between
walls, one loop) are of the order of the shipped held-out ``maze``.
"""
import argparse
from collections import deque
import os
import sys

import numpy as np
import yaml

# Edge keys: ('v', r, c) is the wall between cells (r, c) and (r, c + 1) (a vertical wall at
# x = (c + 1) S); ('h', r, c) between (r, c) and (r + 1, c) (horizontal, at y = (r + 1) S).
TUNING_SEEDS = tuple(range(0, 20))
HELD_OUT_SEEDS = tuple(range(1000, 1020))


def carve(rows, cols, rng):
    """The set of open edges of a perfect maze (randomised depth-first search)."""
    seen = np.zeros((rows, cols), dtype=bool)
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    seen[start] = True
    stack, open_edges = [start], set()
    while stack:
        r, c = stack[-1]
        options = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= r + dr < rows and 0 <= c + dc < cols and not seen[r + dr, c + dc]]
        if not options:
            stack.pop()
            continue
        nr, nc = options[int(rng.integers(len(options)))]
        open_edges.add(edge((r, c), (nr, nc)))
        seen[nr, nc] = True
        stack.append((nr, nc))
    return open_edges


def edge(a, b):
    """The edge key between two 4-neighbouring cells."""
    (r0, c0), (r1, c1) = sorted((a, b))
    return ('v', r0, c0) if r0 == r1 else ('h', r0, c0)


def all_edges(rows, cols):
    """Every interior edge of the grid, in a fixed order."""
    return ([('v', r, c) for r in range(rows) for c in range(cols - 1)] +
            [('h', r, c) for r in range(rows - 1) for c in range(cols)])


def neighbours(cell, rows, cols, open_edges):
    r, c = cell
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        n = (r + dr, c + dc)
        if 0 <= n[0] < rows and 0 <= n[1] < cols and edge(cell, n) in open_edges:
            yield n


def bfs(start, rows, cols, open_edges):
    """{cell: steps from ``start``} over the open edges."""
    dist, queue = {start: 0}, deque([start])
    while queue:
        cell = queue.popleft()
        for n in neighbours(cell, rows, cols, open_edges):
            if n not in dist:
                dist[n] = dist[cell] + 1
                queue.append(n)
    return dist


def _closed_runs(closed):
    """(first, past the last) index of each run of consecutive True values in ``closed``."""
    runs, i = [], 0
    while i < len(closed):
        if not closed[i]:
            i += 1
            continue
        first = i
        while i < len(closed) and closed[i]:
            i += 1
        runs.append((first, i))
    return runs


def wall_boxes(rows, cols, size, wall, open_edges):
    """Boxes (centre, size) of the closed interior edges, collinear runs merged."""
    boxes = []
    for c in range(cols - 1):           # vertical walls at x = (c + 1) size, runs along r
        closed = [('v', r, c) not in open_edges for r in range(rows)]
        for r0, r1 in _closed_runs(closed):
            y0, y1 = r0 * size, r1 * size
            boxes.append(((c + 1) * size, (y0 + y1) / 2.0, wall, y1 - y0))
    for r in range(rows - 1):           # horizontal walls at y = (r + 1) size, runs along c
        closed = [('h', r, c) not in open_edges for c in range(cols)]
        for c0, c1 in _closed_runs(closed):
            x0, x1 = c0 * size, c1 * size
            boxes.append(((x0 + x1) / 2.0, (r + 1) * size, x1 - x0, wall))
    return boxes


def generate(seed, rows=4, cols=4, cell_size=3.0, loops=1, wall=0.3, jitter=0.8):
    """A maze world as a dict of the world-file schema, plus its grid (for tests).

    Returns ``(world, info)``: ``info`` holds ``open_edges``, ``start_cell``, ``goal_cell`` and
    ``rows`` / ``cols`` / ``cell_size``."""
    if rows < 2 or cols < 2:
        raise ValueError('a maze needs at least 2 x 2 cells, got %d x %d' % (rows, cols))
    if not 1.0 <= cell_size <= 20.0:
        raise ValueError('cell_size must be in [1, 20] m, got %r' % cell_size)
    if not 0.05 <= wall < cell_size / 2.0:
        raise ValueError('wall must be in [0.05, cell_size / 2) m, got %r' % wall)
    if loops < 0:
        raise ValueError('loops must be >= 0, got %r' % loops)
    rng = np.random.default_rng(seed)
    open_edges = carve(rows, cols, rng)
    closed = [e for e in all_edges(rows, cols) if e not in open_edges]
    for k in rng.permutation(len(closed))[:loops]:
        open_edges.add(closed[int(k)])
    corners = [(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1)]
    start_cell = corners[int(rng.integers(4))]
    dist = bfs(start_cell, rows, cols, open_edges)
    far = max(dist.values())
    candidates = sorted(cell for cell, k in dist.items() if k == far)
    goal_cell = candidates[int(rng.integers(len(candidates)))]

    def centre(cell):
        return [round((cell[1] + 0.5) * cell_size, 6), round((cell[0] + 0.5) * cell_size, 6)]

    sx, sy = centre(start_cell)
    gx, gy = centre(goal_cell)
    yaw = float(np.arctan2(gy - sy, gx - sx))
    j = max(0.0, min(jitter, cell_size / 2.0 - wall / 2.0 - 0.6))
    obstacles = [dict(type='box', center=[round(x, 6), round(y, 6)],
                      size=[round(w, 6), round(h, 6)])
                 for x, y, w, h in wall_boxes(rows, cols, cell_size, wall, open_edges)]
    world = dict(name='maze_gen_%d' % seed,
                 size=[round(cols * cell_size, 6), round(rows * cell_size, 6)],
                 robot=dict(radius=0.2, start=[sx, sy, round(yaw, 6)],
                            start_jitter=[round(j, 6), round(j, 6), 0.8]),
                 goal=dict(position=[gx, gy], radius=0.5),
                 obstacles=obstacles)
    info = dict(open_edges=open_edges, start_cell=start_cell, goal_cell=goal_cell,
                rows=rows, cols=cols, cell_size=cell_size, path_cells=far)
    return world, info


def world_text(world, seed, argv_line):
    """The world file's text: a header comment naming how it was made, then the YAML."""
    head = ('# Generated maze (uhlm_ros.experiments.mazes), seed %d: %s\n'
            '# Do not edit: regenerate with the same command.\n' % (seed, argv_line))
    return head + yaml.safe_dump(world, default_flow_style=None, sort_keys=False)


def write(seed, out_dir, argv_line='', **kw):
    """Write ``maze_gen_<seed>.yaml`` into ``out_dir``; returns its path."""
    world, _ = generate(seed, **kw)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, '%s.yaml' % world['name'])
    with open(path, 'w') as f:
        f.write(world_text(world, seed, argv_line))
    return path


def parse_seeds(text):
    """'3' -> [3]; '0-19' -> [0..19]; '1,4,7' -> [1, 4, 7]."""
    seeds = []
    for part in text.split(','):
        if '-' in part.strip()[1:]:
            a, b = part.rsplit('-', 1)
            seeds.extend(range(int(a), int(b) + 1))
        else:
            seeds.append(int(part))
    return seeds


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument('--seed', type=int, help='one maze')
    g.add_argument('--seeds', help="a set: '0-19' (tuning), '1000-1019' (held out), '1,2,5'")
    p.add_argument('--cells', type=int, nargs=2, default=(4, 4), metavar=('R', 'C'))
    p.add_argument('--cell-size', type=float, default=3.0)
    p.add_argument('--loops', type=int, default=1, help='interior walls removed after carving')
    p.add_argument('--wall', type=float, default=0.3, help='wall thickness (m)')
    p.add_argument('--out', required=True)
    args = p.parse_args(argv)
    try:
        seeds = [args.seed] if args.seed is not None else parse_seeds(args.seeds)
    except ValueError:
        p.error('--seeds: expected e.g. 0-19 or 1,2,5, got %r' % args.seeds)
    line = 'python -m uhlm_ros.experiments.mazes --seed {seed} --cells %d %d --cell-size %g ' \
        '--loops %d --wall %g' % (args.cells[0], args.cells[1], args.cell_size, args.loops,
                                  args.wall)
    try:
        for s in seeds:
            print(write(s, args.out, line.format(seed=s), rows=args.cells[0],
                        cols=args.cells[1], cell_size=args.cell_size, loops=args.loops,
                        wall=args.wall))
    except ValueError as e:
        print('mazes: %s' % e, file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
