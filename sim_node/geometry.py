"""Plain 2D geometry of world obstacles (pure Python + numpy; no pymunk, no rclpy).

Used to validate world files (is the start free?), and as ground truth for planning-style checks
(is the goal reachable on a grid of free space inflated by the robot radius?). The grid leaves
out moving obstacles (motion speed > 0), as it leaves out doors: the ways it finds are those of
the world without them, the shortest there can be.
"""
from collections import deque
import math

import numpy as np


def box_vertices(center, size, angle):
    """Corners of a `size` = (width, height) rectangle at `center` rotated by `angle`, CCW."""
    cx, cy = center
    hw, hh = size[0] / 2.0, size[1] / 2.0
    c, s = math.cos(angle), math.sin(angle)
    return tuple((cx + c * x - s * y, cy + s * x + c * y)
                 for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)))


def signed_area(points):
    """Shoelace area: positive for counter-clockwise vertex order."""
    n = len(points)
    return 0.5 * sum(points[i][0] * points[(i + 1) % n][1] - points[(i + 1) % n][0] * points[i][1]
                     for i in range(n))


def polygon_centroid(points):
    """Area centroid (x, y) of a simple polygon (either vertex order)."""
    n = len(points)
    a = cx = cy = 0.0
    for i in range(n):
        (x0, y0), (x1, y1) = points[i], points[(i + 1) % n]
        cross = x0 * y1 - x1 * y0
        a += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    return (cx / (3.0 * a), cy / (3.0 * a))


def is_convex(points):
    """True when the CCW polygon `points` is convex (collinear vertices allowed)."""
    n = len(points)
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = points[i], points[(i + 1) % n], points[(i + 2) % n]
        if (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) < -1e-12:
            return False
    return True


def _segment_distance(p, a, b):
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    den = dx * dx + dy * dy
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / den))
    return math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy)


def distance_to_polygon(p, vertices):
    """Signed distance from point p to a convex CCW polygon (negative inside)."""
    n = len(vertices)
    d = min(_segment_distance(p, vertices[i], vertices[(i + 1) % n]) for i in range(n))
    inside = all((vertices[(i + 1) % n][0] - vertices[i][0]) * (p[1] - vertices[i][1])
                 - (vertices[(i + 1) % n][1] - vertices[i][1]) * (p[0] - vertices[i][0]) > 0.0
                 for i in range(n))
    return -d if inside else d


def distance_to_obstacle(p, obstacle):
    """Signed distance from p to a Circle, Box or Polygon (negative inside)."""
    if hasattr(obstacle, 'radius'):
        return math.hypot(p[0] - obstacle.center[0], p[1] - obstacle.center[1]) - obstacle.radius
    return distance_to_polygon(p, obstacle.vertices())


def occupancy_grid(spec, resolution=0.05, inflate=None):
    """Boolean grid (ny, nx), True where a disc of radius `inflate` (default: the robot radius)
    centred at the cell centre would touch a static obstacle or a wall. Cell (j, i) has centre
    ((i + 0.5) * resolution, (j + 0.5) * resolution)."""
    if not resolution > 0:
        raise ValueError('resolution must be > 0, got %r' % (resolution,))
    r = spec.robot_radius if inflate is None else float(inflate)
    w, h = spec.size
    nx, ny = int(math.ceil(w / resolution)), int(math.ceil(h / resolution))
    xs = (np.arange(nx) + 0.5) * resolution
    ys = (np.arange(ny) + 0.5) * resolution
    X, Y = np.meshgrid(xs, ys)
    occ = (X < r) | (X > w - r) | (Y < r) | (Y > h - r)
    for obs in spec.obstacles:
        motion = getattr(obs, 'motion', None)
        if motion is not None and motion.speed > 0.0:
            continue            # a moving obstacle is absent from the grid (module docstring)
        occ |= _distance_field(X, Y, obs) < r
    return occ


def _distance_field(X, Y, obs):
    if hasattr(obs, 'radius'):
        return np.hypot(X - obs.center[0], Y - obs.center[1]) - obs.radius
    v = obs.vertices()
    n = len(v)
    d = np.full(X.shape, np.inf)
    inside = np.ones(X.shape, dtype=bool)
    for i in range(n):
        (ax, ay), (bx, by) = v[i], v[(i + 1) % n]
        dx, dy = bx - ax, by - ay
        t = np.clip(((X - ax) * dx + (Y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        d = np.minimum(d, np.hypot(X - ax - t * dx, Y - ay - t * dy))
        inside &= dx * (Y - ay) - dy * (X - ax) > 0.0
    return np.where(inside, -d, d)


def grid_path_length(spec, resolution=0.05, start=None, goal=None):
    """Length (m) of the shortest 4-connected (Manhattan) grid path of the robot disc from the
    start to within the goal radius, over free space inflated by the robot radius; None if none."""
    occ = occupancy_grid(spec, resolution)
    ny, nx = occ.shape
    sx, sy = (spec.start[:2] if start is None else start[:2])
    gx, gy = spec.goal if goal is None else goal

    def cell(x, y):
        return (min(ny - 1, max(0, int(y / resolution))), min(nx - 1, max(0, int(x / resolution))))

    s = cell(sx, sy)
    if occ[s]:
        return None
    xs = (np.arange(nx) + 0.5) * resolution
    ys = (np.arange(ny) + 0.5) * resolution
    X, Y = np.meshgrid(xs, ys)
    target = (np.hypot(X - gx, Y - gy) <= spec.goal_radius) & ~occ
    if not target.any():
        return None
    dist = np.full(occ.shape, np.inf)
    dist[s] = 0.0
    queue = deque([s])  # BFS on 4-neighbours; cells * resolution = length in metres
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    while queue:
        j, i = queue.popleft()
        if target[j, i]:
            return float(dist[j, i]) * resolution
        for dj, di in steps:
            jj, ii = j + dj, i + di
            if 0 <= jj < ny and 0 <= ii < nx and not occ[jj, ii] and dist[jj, ii] == np.inf:
                dist[jj, ii] = dist[j, i] + 1.0
                queue.append((jj, ii))
    return None


def goal_reachable(spec, resolution=0.05):
    """True when the robot disc can reach the goal region from the nominal start (grid BFS)."""
    return grid_path_length(spec, resolution) is not None
