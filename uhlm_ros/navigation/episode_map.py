"""An occupancy grid of one episode and a planner with the freespace assumption (``rules: map``).

A memoryless boundary follower cannot know which side of an obstacle is the long way; in a maze the
wrong side costs a whole wall system. The roboticist's answer in an unknown static world is
*planning with the freespace assumption* (Koenig, Tovey and Smirnov 2003; D* Lite navigation,
Koenig and Likhachev 2002): map what the sensors have shown in this episode, treat every unknown
cell as free, steer along the shortest path on that map, and replan when the map changes. On a
finite grid this is complete: every time the robot cannot follow its plan it has learned a new
blocked cell, and there are finitely many. Nothing here is learned across episodes:
:meth:`EpisodeMap.reset` forgets everything. A *prior* (:meth:`EpisodeMap.set_prior`) is the one
way in for knowledge from earlier episodes: the obstacle points the map memory remembers
(:mod:`uhlm_ros.navigation.map_memory`, ``map.memory``), marked as beam end points when the grid is
built; :meth:`EpisodeMap.episode_marks` hands back what this episode itself has seen. In a static
world a prior point is an obstacle and the completeness argument above is unchanged (fewer cells
are left to learn). In a world that changes it may not be: a cell marked only by prior points is
cleared once the beams of ``memory_forget`` observations have passed through it with none ending
there (:meth:`EpisodeMap.forgotten_prior` names its points, which the memory then drops), so a
door that opened is found open again. The prior is in the odom frame, so it is right only while
that frame stays fixed across episodes (the sim node's odom is the world frame; a real robot's
drifting odom would need a localised frame).

Pure (numpy only, no rclpy). Conventions: metres, the odom frame of the pose; the 12 sector
distances of :mod:`uhlm_ros.navigation.features` (sector j centred on body angle
``-pi + j pi / 6``).

Map
---
A grid of ``cell`` metres spanning the box of the episode's first pose and the goal, widened by
``margin`` on every side (cells outside the grid count as blocked; when the planner finds no
path the margin is doubled and the grid rebuilt from the stored marks, up to ``max_extent``).

* *Marks* (obstacle cells): the end point of every beam that returned (a sector reading below
  ``range_max``), a little beyond the reading (``cell / 4``) so that the mark lies in the
  obstacle. With 12 beams 30 degrees apart the end points on a wall are ``0.52 r`` apart at
  range ``r``, so a wall seen from afar is a dotted line the planner would thread; two
  neighbouring beams whose end points are nearer than ``join`` are therefore joined by a
  *soft* wall segment (a wall between two returns is the likely reading). Soft marks are
  cleared again by any later beam that passes through them (an opening where the join guessed
  a wall); this episode's own beam end points are never cleared in it (a prior point may be:
  above).
* *Inflation*: a cell within ``inflation`` of a mark is *lethal* (the robot's centre cannot be
  there: robot radius plus a margin); a cell within ``clearance`` costs ``1 +
  clearance_cost`` per metre instead of 1, so the planned path keeps off walls where there is
  room (the boundary follower's ``follow_distance`` is 0.6 m). Counts per cell (how many marks
  cover it) make clearing exact.
* *Unknown is free* (the freespace assumption): a cell no beam has marked costs 1 per metre.

Planner
-------
The cost-to-goal field ``D`` over the grid (8-connected, octile step lengths, a step into a cell
costs its length times that cell's weight: ``D[a] = min_n (D[n] + |a - n| w[a])``) is computed
from the goal cell by Dijkstra's algorithm (scipy's compiled ``csgraph.dijkstra``) over a graph
whose structure is built once per grid shape; the graph with its edge costs is kept between the
plans on one grid, and only the costs of the edges into cells whose weight changed are computed
again, in place.

*A bounded plan.* A replan needs the field only where it is read: at the robot, down its
descent (every cell there lies lower) and at the hit point of the boundary rules. A replan
therefore stops Dijkstra at a bound (scipy's ``limit``) of ``bound_factor`` times the robot's
value in the previous plan plus ``bound_margin`` cells; a cell past it reads as unreachable.
Below the bound every value is the full field's, bit for bit (Dijkstra settles the cells in
the order of their value; the same sums in the same floating-point operations), and a read of a
cell past it (the robot moved off the bounded part, it stands in a lethal cell, or the hit
point lies past it) completes the field over the whole grid first. The plan is the same; it
costs the part of the grid nearer the goal than the robot. The *path*
from the robot's cell descends ``D``; the planned bearing is the bearing of the path point
``lookahead`` metres ahead, the planned distance is the straight distance to that point plus its
``D`` (octile lengths: at most 8 % above the Euclidean length in open space).

*Replanning trigger*: the field is recomputed only when a cell that became lethal lies on the
current path (or on the next ``lookahead`` metres of the robot's own descent, which differs
from the stored path once the boundary follower has taken the robot off it), when a soft mark
was cleared (a way may have opened), or when the goal moved.

*No path* (the goal cell cut off, the robot boxed in by marks, a pose outside the grid, bad
input): :meth:`EpisodeMap.sense` returns None and the rule base uses the true goal, i.e. the
boundary rules of :mod:`uhlm_ros.navigation.boundary` exactly (the fallback). A non-finite
sector reading is not marked (no mark is better than a wrong one); a non-finite pose or goal is
refused by the agent before it gets here, and ``sense`` returns None for one as well.
"""
from dataclasses import dataclass
import math

import numpy as np
# At import, not at the first plan: loading scipy.sparse takes about 0.3 s, which would
# otherwise fall into the first episode of a run.
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from sim_node.params import spec
from uhlm_ros.navigation.map_memory import check_memory
SQRT2 = math.sqrt(2.0)
# The 8 neighbours (row, column offsets) and their step lengths in cells.
_NEIGHBOURS = ((0, 1, 1.0), (0, -1, 1.0), (1, 0, 1.0), (-1, 0, 1.0),
               (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2))
_NEIGHBOUR_DI = np.array([di for di, _, _ in _NEIGHBOURS])
_NEIGHBOUR_DJ = np.array([dj for _, dj, _ in _NEIGHBOURS])
_NEXT = tuple((k + 1) % 12 for k in range(12))     # the next sector
_SECTOR_ANGLES = -math.pi + np.arange(12) * (math.pi / 6.0)
# A grid side never exceeds this many cells (a typo cannot allocate gigabytes).
MAX_SIDE_CELLS = 2000
# Up to this many newly marked cells are covered one at a time (_cover_few), more with numpy.
_FEW = 8
# A field value this large is "unreachable" (finite, so that sums stay finite).
_FAR = 1e12


@dataclass(frozen=True)
class MapConfig:
    """Thresholds of the episode map (metres unless stated)."""

    cell: float = spec(0.25, 'Grid cell side (m).', min=0.02, max=2.0)
    inflation: float = spec(0.3, 'Cells within this of a mark are blocked (robot radius plus a '
                            'margin, m).', min=0.0, max=10.0)
    clearance: float = spec(0.6, 'Cells within this of a mark cost more (m; >= inflation).',
                            min=0.0, max=10.0)
    clearance_cost: float = spec(2.0, 'Extra cost per metre in the clearance zone (0: none).',
                                 min=0.0, max=100.0)
    join: float = spec(1.0, 'Neighbouring beam end points nearer than this are joined by a soft '
                       'wall, cleared by a later beam through it (m; 0: off).', min=0.0,
                       max=10.0)
    lookahead: float = spec(1.0, 'The planned bearing is that of the path point this far ahead '
                            '(m).', min=0.01, max=10.0)
    margin: float = spec(3.0, 'The grid spans the first pose and the goal plus this on every '
                         'side, doubled when no path is found (m).', min=0.1, max=1000.0)
    max_extent: float = spec(100.0, 'The grid never grows beyond this side (m; no path then: '
                             'the boundary rules).', min=0.2, max=10000.0)
    # The map memory (navigation.map_memory): a model of the world the map keeps.
    memory: bool = spec(True, 'Remember, across episodes, the obstacle points the episode map '
                        'marked (ART-2 over their positions, radius memory_radius), forgetting '
                        'those found gone (memory_forget), and start every episode\'s map from '
                        'them (a learned model of the world, Dyna-style; a departure from the '
                        'paper); saved with the learned state. False: every episode\'s map '
                        'starts empty (the rule base alone).', read_only=True)
    memory_radius: float = spec(0.1, 'ART-2 radius (m) of one remembered obstacle point (points '
                                'nearer than this to a centre are averaged into it).',
                                min=0.01, max=1.0, read_only=True)
    memory_max: int = spec(20000, 'Cap on remembered obstacle points (the nearest captures '
                           'when full).', min=1, max=1000000, read_only=True)
    memory_forget: int = spec(3, 'A remembered obstacle point is forgotten, in the episode and '
                              'in the memory, once the beams of this many observations have '
                              'passed through its cell with no return there in the episode '
                              '(a door that opened, an obstacle that moved; 0: never forget).',
                              min=0, max=1000, read_only=True)

    def __post_init__(self):
        for name in ('cell', 'inflation', 'clearance', 'clearance_cost', 'join', 'lookahead',
                     'margin', 'max_extent'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError('map.%s must be finite and >= 0, got %r' % (name, v))
        if not 0.02 <= self.cell <= 2.0:
            raise ValueError('map.cell must be in [0.02, 2] m, got %r' % self.cell)
        if self.clearance < self.inflation:
            raise ValueError('map.clearance must be >= map.inflation')
        if self.margin <= 0.0 or self.lookahead <= 0.0:
            raise ValueError('map.margin and map.lookahead must be > 0')
        if self.max_extent < 2.0 * self.margin:
            raise ValueError('map.max_extent must be >= 2 map.margin')
        if self.max_extent / self.cell > MAX_SIDE_CELLS:
            raise ValueError('map.max_extent / map.cell must be <= %d (cells on a side), '
                             'got %.0f' % (MAX_SIDE_CELLS, self.max_extent / self.cell))
        check_memory(self.memory_radius, self.memory_max)
        if isinstance(self.memory_forget, bool) or \
                not isinstance(self.memory_forget, (int, np.integer)) or self.memory_forget < 0:
            raise ValueError('map.memory_forget must be an integer >= 0, got %r'
                             % (self.memory_forget,))


def _edges_of(shape):
    """(indptr, dst, length, incoming) of the 8-connected graph of a grid of ``shape``: CSR
    rows by source cell n, an edge to each neighbour a on the grid of length ``|a - n|``, and
    ``incoming[a]`` the indices of the edges into a (-1 padded)."""
    ny, nx = shape
    flat = np.arange(ny * nx).reshape(shape)
    src, dst, length = [], [], []
    for di, dj, ln in _NEIGHBOURS:
        # a = (i, j) entered from n = (i - di, j - dj), both on the grid
        dst.append(flat[max(di, 0):ny + min(di, 0), max(dj, 0):nx + min(dj, 0)].ravel())
        src.append(flat[max(-di, 0):ny + min(-di, 0), max(-dj, 0):nx + min(-dj, 0)].ravel())
        length.append(np.full(dst[-1].size, ln))
    src, dst, length = np.concatenate(src), np.concatenate(dst), np.concatenate(length)
    order = np.lexsort((dst, src))
    indptr = np.searchsorted(src[order], np.arange(ny * nx + 1))
    dst, length = dst[order].astype(np.int32), length[order]
    incoming = np.full((ny * nx, len(_NEIGHBOURS)), -1, dtype=np.int64)
    by_dst = np.argsort(dst, kind='stable')
    first = np.searchsorted(dst[by_dst], np.arange(ny * nx))
    incoming[dst[by_dst], np.arange(dst.size) - first[dst[by_dst]]] = by_dst
    for a in (indptr, dst, length, incoming):
        a.setflags(write=False)         # shared by every map of this grid shape
    return indptr, dst, length, incoming


# The graphs of the latest grid shapes (_edges_of), shared by the maps of one process.
_EDGES = {}


def _disc(radius_cells):
    """Row and column offsets of the cells whose centres are within ``radius_cells``."""
    radius_cells += 1e-9                 # 0.3 / 0.1 is 2.9999999999999996
    r = int(math.floor(radius_cells))
    ii, jj = np.mgrid[-r:r + 1, -r:r + 1]
    keep = ii * ii + jj * jj <= radius_cells * radius_cells
    return ii[keep], jj[keep]


class EpisodeMap:
    """The occupancy grid and the cost-to-goal field of one episode (see the module docstring)."""

    # A replan's Dijkstra stops at bound_factor times the robot's previous value plus
    # bound_margin cells (False: every plan over the whole grid; the same plan, kept for the
    # benchmark and the tests that compare them).
    bounded = True
    bound_factor = 1.25
    bound_margin = 12.0

    def __init__(self, config=MapConfig()):
        self.config = config
        self.reset()

    # ------------------------------------------------------------------ episode state
    def reset(self):
        """A new episode: no grid, no marks, no plan."""
        self.shape = None
        self.origin = None
        self.goal = None
        self._margin = self.config.margin
        self._hard_points = []      # beam end points (x, y) of the episode, for rebuilds
        self._n_prior = 0           # ... of which the first _n_prior are the prior's
        self._forgotten = np.zeros(0, dtype=bool)   # prior points forgotten this episode
        self._prior_flat = np.zeros(0, dtype=np.int64)  # their cells (-1: outside, forgotten)
        self._any_prior_only = False    # a prior cell no beam of this episode ended in
        self._any_soft = False      # a soft mark exists (rebuilt grids drop them)
        self.field = None
        self.path = None            # flat cell indices from the planning cell to the goal
        self._path_mask = None
        self.no_path = False
        self.replans = 0
        self.stale = False
        # The last observation and its answer: the same observation asked again (a probe
        # that is undone and repeated, as the Gymnasium environment does) changes nothing.
        self._last_key, self._last_answer = None, None
        self.replanned = False

    def set_prior(self, points):
        """Start this episode from obstacle ``points`` (N x 2, odom frame) remembered from
        earlier episodes: they are marked as beam end points when the grid is built. Only
        before the first observation of an episode (after :meth:`reset`); rows that are not
        finite are dropped. Returns the number of points taken."""
        if self.shape is not None:
            raise ValueError('set_prior: the episode has started (call reset first)')
        pts = np.asarray(points, dtype=float)
        if pts.size == 0:
            pts = pts.reshape(0, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError('prior points must be N x 2, got shape %s' % (pts.shape,))
        pts = pts[np.isfinite(pts).all(axis=1)]
        self._hard_points = list(map(tuple, pts.tolist()))
        self._n_prior = len(self._hard_points)
        self._forgotten = np.zeros(self._n_prior, dtype=bool)
        return self._n_prior

    def episode_marks(self):
        """The beam end points (N x 2) this episode has marked itself (not the prior's)."""
        pts = self._hard_points[self._n_prior:]
        return np.array(pts, dtype=float).reshape(-1, 2)

    def forgotten_prior(self):
        """Indices (into the points given to :meth:`set_prior`) of the prior points this
        episode has forgotten (``memory_forget``: beams passed through their cell and none
        ended there); the map memory drops them at the episode's end."""
        return np.flatnonzero(self._forgotten)

    # ------------------------------------------------------------------ geometry
    def _make_grid(self, lo, hi):
        c = self.config.cell
        ny = int(math.ceil((hi[1] - lo[1]) / c)) + 2     # +2: a blocked border row each side
        nx = int(math.ceil((hi[0] - lo[0]) / c)) + 2
        self.origin = (lo[0] - c, lo[1] - c)
        self.shape = (ny, nx)
        self.hard = np.zeros(self.shape, dtype=bool)
        self.soft = np.zeros(self.shape, dtype=bool)
        self.lethal_count = np.zeros(self.shape, dtype=np.int32)
        self.near_count = np.zeros(self.shape, dtype=np.int32)
        self.border = np.zeros(self.shape, dtype=bool)
        self.prior_only = np.zeros(self.shape, dtype=bool)  # prior cells no beam ended in
        self.passes = np.zeros(self.shape, dtype=np.int32)  # observations passing through
        self.border[0, :] = self.border[-1, :] = self.border[:, 0] = self.border[:, -1] = True
        self._lethal_disc = _disc(self.config.inflation / c)
        self._near_disc = _disc(self.config.clearance / c)
        self._neighbour_offsets = [(di * nx + dj, ln) for di, dj, ln in _NEIGHBOURS]
        # the discs as (row, column, flat) offsets and their radius in cells, for _cover_few
        self._lethal_offsets, self._near_offsets = (
            ([(di, dj, di * nx + dj) for di, dj in zip(ii.tolist(), jj.tolist())],
             int(np.abs(ii).max(initial=0)))
            for ii, jj in (self._lethal_disc, self._near_disc))
        # the points of a soft wall between two beam end points, as fractions of the way
        self._join_steps = np.linspace(0.0, 1.0, int(math.ceil(self.config.join / (0.5 * c))) + 1)
        self.field = None
        self.path, self._path_mask = None, None
        self._graph = None              # _edges(), taken at the first plan on this grid
        self._costs = None              # the graph with the edge costs of the last plan
        self._w = None                  # the weights of the last plan on this grid
        self._bound = math.inf          # its Dijkstra bound (cells; inf: the whole grid)
        self._downhill = {}             # _next_cell() of the cells descended this plan
        self._field_list = None         # the field as a list, for _next_cell

    def _build(self, pose, goal):
        """A grid around the box of ``pose`` and ``goal`` (and every mark so far)."""
        pts = [(pose[0], pose[1]), (goal[0], goal[1])] + self._hard_points
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        m = self._margin
        lo, hi = (min(xs) - m, min(ys) - m), (max(xs) + m, max(ys) + m)
        if max(hi[0] - lo[0], hi[1] - lo[1]) > self.config.max_extent:
            # Keep the grid within max_extent: centred on the box of pose and goal only.
            cx, cy = 0.5 * (pose[0] + goal[0]), 0.5 * (pose[1] + goal[1])
            h = 0.5 * self.config.max_extent
            lo, hi = (cx - h, cy - h), (cx + h, cy + h)
        self._make_grid(lo, hi)
        if self._hard_points:
            pts = np.array(self._hard_points)
            keep = np.ones(len(pts), dtype=bool)
            keep[:self._n_prior] = ~self._forgotten
            self._mark(pts[keep], hard=True)
            self._note_prior(pts)

    def _flat_of(self, points):
        """Flat cell index of each of ``points`` (N x 2), -1 outside the grid."""
        i, j, inside = self._rows_columns(points)
        return np.where(inside, i * self.shape[1] + j, -1)

    def _note_prior(self, pts):
        """(Re)build the prior's cells on this grid from every mark ``pts`` (N x 2, the prior's
        first): a cell marked by a prior point that no beam of this episode ended in is *prior
        only*, the cells forgetting may clear."""
        if not self._n_prior or self.config.memory_forget <= 0:
            return
        prior = self._flat_of(pts[:self._n_prior])
        prior[self._forgotten] = -1
        self._prior_flat = prior
        po = self.prior_only.ravel()
        po[prior[prior >= 0]] = True
        own = self._flat_of(pts[self._n_prior:]) if len(pts) > self._n_prior else prior[:0]
        po[own[own >= 0]] = False
        self._any_prior_only = bool(po.any())

    def _returned(self, points):
        """Beams ended at ``points``: their cells are this episode's own marks now."""
        if self._any_prior_only:
            flat = self._flat_of(points)
            flat = flat[flat >= 0]
            self.prior_only.ravel()[flat] = False
            self.passes.ravel()[flat] = 0

    def _passed(self, flat):
        """The beams of one observation passed through cells ``flat`` (flat indices): count it
        for each prior-only cell among them, and forget those that reach ``memory_forget`` (in
        the grid now, in the memory at the episode's end). True if a cell was cleared."""
        flat = flat[self.prior_only.ravel()[flat]]
        if flat.size == 0:
            return False
        flat = np.unique(flat)      # the prior-only cells alone: most beams pass none
        passes = self.passes.ravel()
        passes[flat] += 1
        gone = flat[passes[flat] >= self.config.memory_forget]
        if gone.size == 0:
            return False
        passes[gone] = 0
        i, j = gone // self.shape[1], gone % self.shape[1]
        self.prior_only[i, j] = False
        self.hard[i, j] = False
        bare = ~self.soft[i, j]          # a soft mark there keeps covering the cell
        i, j = i[bare], j[bare]
        self._cover(i, j, self._lethal_disc, self.lethal_count, -1)
        self._cover(i, j, self._near_disc, self.near_count, -1)
        forgotten = np.isin(self._prior_flat, gone)
        self._forgotten |= forgotten
        self._prior_flat[forgotten] = -1
        self._any_prior_only = bool(self.prior_only.any())
        return True

    def cell_of(self, x, y):
        """(row, column) of the point (x, y), or None outside the grid."""
        if self.shape is None or not (math.isfinite(x) and math.isfinite(y)):
            return None
        c = self.config.cell
        j = int(math.floor((x - self.origin[0]) / c))
        i = int(math.floor((y - self.origin[1]) / c))
        if 0 <= i < self.shape[0] and 0 <= j < self.shape[1]:
            return i, j
        return None

    def centre(self, i, j):
        """The point at the centre of cell (i, j)."""
        c = self.config.cell
        return self.origin[0] + (j + 0.5) * c, self.origin[1] + (i + 0.5) * c

    def _rows_columns(self, points):
        """Row and column of each of ``points`` (N x 2), and whether it is inside the grid."""
        c = self.config.cell
        j = np.floor((points[:, 0] - self.origin[0]) / c).astype(np.int64)
        i = np.floor((points[:, 1] - self.origin[1]) / c).astype(np.int64)
        return i, j, (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])

    def _cells(self, points):
        """Row and column arrays of ``points`` (N x 2) inside the grid."""
        i, j, inside = self._rows_columns(points)
        return i[inside], j[inside]

    def _flat_inside(self, x, y):
        """Flat cell indices of the points (x[k], y[k]) inside the grid (the cells of
        :meth:`_rows_columns`, without stacking the coordinates first)."""
        c = self.config.cell
        j = np.floor((x - self.origin[0]) / c).astype(np.int64)
        i = np.floor((y - self.origin[1]) / c).astype(np.int64)
        ny, nx = self.shape
        inside = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        return (i * nx + j)[inside]

    def _flat_within(self, x, y):
        """:meth:`_flat_inside` of points known to lie a cell or more inside the grid's edge
        (:meth:`_well_inside`): every ``(x - x0) / c`` is at least 1, where truncation is the
        floor, and no point is dropped."""
        c = self.config.cell
        j = ((x - self.origin[0]) / c).astype(np.int64)
        i = ((y - self.origin[1]) / c).astype(np.int64)
        i *= self.shape[1]
        i += j
        return i

    def _well_inside(self, x, y, reach):
        """True if every point within ``reach`` of (x, y), per coordinate, lies a cell or more
        inside the grid's edge (then :meth:`_flat_within` may stand for :meth:`_flat_inside`;
        rounding moves no point by a cell)."""
        c = self.config.cell
        ox, oy = self.origin
        ny, nx = self.shape
        return (x - reach - ox >= c and x + reach - ox <= (nx - 1) * c and
                y - reach - oy >= c and y + reach - oy <= (ny - 1) * c)

    def _lethal_at(self, flat):
        """True if any of the cells ``flat`` (flat indices) is lethal now (only those cells
        are read: the whole-grid :attr:`lethal` is not built on every step)."""
        if len(flat) <= _FEW:           # a descent's few cells: no numpy call
            counts, border = self.lethal_count.ravel(), self.border.ravel()
            return any(counts[f] > 0 or border[f] for f in flat)
        return bool((self.lethal_count.ravel()[flat] > 0).any() or
                    self.border.ravel()[flat].any())

    @property
    def lethal(self):
        """Cells the robot's centre must not enter (within ``inflation`` of a mark, or the
        grid's border)."""
        return (self.lethal_count > 0) | self.border

    # ------------------------------------------------------------------ marking
    def _cover(self, i, j, disc, counts, sign):
        """Add ``sign`` to ``counts`` over the disc around each cell (i, j)."""
        di, dj = disc
        ii = (i[:, None] + di[None, :]).ravel()
        jj = (j[:, None] + dj[None, :]).ravel()
        keep = (ii >= 0) & (ii < self.shape[0]) & (jj >= 0) & (jj < self.shape[1])
        ii, jj = ii[keep], jj[keep]
        np.add.at(counts.ravel(), ii * self.shape[1] + jj, sign)     # counts is C-contiguous
        return ii, jj

    def _cover_few(self, i, j):
        """:meth:`_cover_new` of a few cells (lists of rows and columns), one cell at a time:
        the same counts (integer sums, in any order) without a dozen numpy calls per disc."""
        ny, nx = self.shape
        lethal, near = self.lethal_count.ravel(), self.near_count.ravel()
        path = self._path_mask.ravel() if self._path_mask is not None else None
        on_path = False
        for a, b in zip(i, j):
            f = a * nx + b
            for counts, (offsets, r) in ((lethal, self._lethal_offsets),
                                         (near, self._near_offsets)):
                if r <= a < ny - r and r <= b < nx - r:    # the whole disc on the grid
                    cells = [f + o for _, _, o in offsets]
                else:
                    cells = [f + o for di, dj, o in offsets
                             if 0 <= a + di < ny and 0 <= b + dj < nx]
                counts[cells] += 1              # distinct cells: no repeated index
                if counts is lethal and path is not None and not on_path:
                    on_path = bool(path[cells].any())
        return on_path

    def _mark(self, points, hard):
        """Mark the cells of ``points``; True when a newly lethal cell is on the path."""
        return self._mark_flat(self._flat_inside(points[:, 0], points[:, 1]), hard)

    def _mark_flat(self, flat, hard):
        """Mark the cells ``flat`` (flat indices on the grid: an array, or a list of a scan's few
        beam end points, sifted in Python without a numpy call per test); True when a newly
        lethal cell is on the path."""
        # Only cells this mark changes: not hard yet (a hard mark on a soft cell makes it hard),
        # not marked at all for a soft one. Most beams end where an earlier one did.
        hard_f, soft_f = self.hard.ravel(), self.soft.ravel()
        if isinstance(flat, list):
            todo = sorted({f for f in flat if not hard_f[f] and (hard or not soft_f[f])})
            if not todo:
                return False
            todo = np.array(todo, dtype=np.int64)
        else:
            done = hard_f[flat]
            if not hard:
                done |= soft_f[flat]
            todo = flat[~done]
            if todo.size == 0:
                return False
            todo = np.unique(todo)
        new = todo[~soft_f[todo]]           # not marked before (none of todo is hard)
        (hard_f if hard else soft_f)[todo] = True
        if not hard:
            self._any_soft = True
        if new.size == 0:
            return False
        return self._cover_new(new // self.shape[1], new % self.shape[1])

    def _cover_new(self, i, j):
        """Cover the cells (i, j), newly marked, with their lethal and clearance discs; True
        when a newly lethal cell is on the path."""
        if i.size <= _FEW:
            return self._cover_few(i.tolist(), j.tolist())
        ii, jj = self._cover(i, j, self._lethal_disc, self.lethal_count, 1)
        self._cover(i, j, self._near_disc, self.near_count, 1)
        if self._path_mask is not None and self._path_mask[ii, jj].any():
            return True
        return False

    def mark(self, points, pose, goal):
        """Mark obstacle points ``(x, y)`` directly, as beam end points (for tests and tools;
        the grid is built around ``pose`` and ``goal`` first if there is none)."""
        if self.shape is None:
            self.goal = (float(goal[0]), float(goal[1]))
            self._build(pose, goal)
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        self._hard_points.extend(map(tuple, pts.tolist()))
        self._returned(pts)
        if self._mark(pts, hard=True):
            self.stale = True

    def _clear_soft(self, flat):
        """Clear soft marks at cells ``flat`` (flat indices; a beam passed there); True if any
        was cleared."""
        flat = flat[self.soft.ravel()[flat] & ~self.hard.ravel()[flat]]
        if flat.size == 0:
            return False
        flat = np.unique(flat)
        i, j = flat // self.shape[1], flat % self.shape[1]
        self.soft[i, j] = False
        self._cover(i, j, self._lethal_disc, self.lethal_count, -1)
        self._cover(i, j, self._near_disc, self.near_count, -1)
        return True

    def observe(self, d, range_max, pose):
        """Mark what the 12 sector distances ``d`` show from ``pose`` (see the docstring).

        The 12 beams are handled as Python floats (numpy's per-call cost exceeds the work on 12
        elements); the arithmetic is the same IEEE operations in the same order, the sines and
        cosines are numpy's, and the beam samples and soft walls (hundreds of points) stay
        vectorised."""
        d = np.asarray(d, dtype=float)
        if d.shape != (12,) or self.shape is None or \
                not all(math.isfinite(v) for v in pose[:3]) or \
                not (math.isfinite(range_max) and range_max > 0.0):
            return
        c = self.config.cell
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        angles = yaw + _SECTOR_ANGLES
        ux, uy = np.cos(angles), np.sin(angles)
        uxl, uyl = ux.tolist(), uy.tolist()
        ox, oy = self.origin
        ny, nx = self.shape
        range_max = float(range_max)
        below = range_max - 1e-6
        beyond = 0.25 * c
        r, hit, ex, ey = [], [], [], []
        hx, hy, ends = [], [], []
        for k, v in enumerate(d.tolist()):
            if v >= 0.0 and v != math.inf:          # finite (NaN fails the first test)
                rk = v if v <= range_max else range_max
                h = v < below
            else:
                rk, h = 0.0, False
            reach = rk + beyond
            exk, eyk = x + uxl[k] * reach, y + uyl[k] * reach
            r.append(rk)
            hit.append(h)
            ex.append(exk)
            ey.append(eyk)
            if h:
                hx.append(exk)
                hy.append(eyk)
                j = math.floor((exk - ox) / c)
                i = math.floor((eyk - oy) / c)
                if 0 <= i < ny and 0 <= j < nx:
                    ends.append(i * nx + j)
        if self._any_prior_only and ends:    # first: a return outweighs a beam passing by
            prior_only, passes = self.prior_only.ravel(), self.passes.ravel()
            for f in ends:
                prior_only[f] = False
                passes[f] = 0
        # Clear soft marks along each beam, short of its end point by a cell, and count the
        # observation for the remembered cells its beams pass through (memory_forget).
        # every sample below (beam points, soft walls between end points) is within this of
        # (x, y) in each coordinate: when that square is well inside, no point needs checking
        flat_of = self._flat_within if self._well_inside(x, y, max(r) + c) \
            else self._flat_inside
        if self._any_soft or self._any_prior_only:
            steps = np.arange(0.5 * c, max(max(r), 0.0), 0.5 * c)
            if steps.size:
                length = np.array([rk - c if h else rk for rk, h in zip(r, hit)])
                along = steps[None, :] < length[:, None]
                px = (x + ux[:, None] * steps[None, :])[along]
                py = (y + uy[:, None] * steps[None, :])[along]
                passed = flat_of(px, py)
                if passed.size and self._any_soft and self._clear_soft(passed):
                    self._any_soft = bool(self.soft.any())
                    self.stale = True
                if passed.size and self._any_prior_only and self._passed(passed):
                    self.stale = True
        if not hx:
            return
        self._hard_points.extend(zip(hx, hy))
        if self._mark_flat(ends, hard=True):
            self.stale = True
        if self.config.join > 0.0:
            # neighbouring returns (sector k and the next) nearer than join: a soft wall
            if not any(hit[k] and hit[_NEXT[k]] for k in range(12)):
                return
            # the gaps by numpy's hypot, one call on all 12 (the same call on the same values)
            gap = np.hypot(np.array([ex[k] - ex[_NEXT[k]] for k in range(12)]),
                           np.array([ey[k] - ey[_NEXT[k]] for k in range(12)])).tolist()
            k = [a for a in range(12) if hit[a] and hit[_NEXT[a]] and gap[a] < self.config.join]
            if k:
                t = self._join_steps
                n = [_NEXT[a] for a in k]
                exk, eyk = np.array([ex[a] for a in k]), np.array([ey[a] for a in k])
                exn, eyn = np.array([ex[a] for a in n]), np.array([ey[a] for a in n])
                px = exk[:, None] + t[None, :] * (exn - exk)[:, None]
                py = eyk[:, None] + t[None, :] * (eyn - eyk)[:, None]
                if self._mark_flat(flat_of(px.ravel(), py.ravel()), hard=False):
                    self.stale = True

    # ------------------------------------------------------------------ planning
    def weights(self):
        """Cost per metre of entering each cell (inf: lethal)."""
        w = np.where(self.near_count > 0, 1.0 + self.config.clearance_cost, 1.0)
        w[self.lethal] = np.inf
        return w

    def _edges(self):
        """The grid's 8-connected graph as a fixed CSR structure: for every cell n, an edge to
        each neighbour a on the grid, of length ``|a - n|`` cells, and for every cell a the
        indices of its incoming edges (-1: none); :meth:`compute_field` only fills in the
        costs. It depends on the grid's shape alone, so grids of one shape share it."""
        graph = _EDGES.get(self.shape)
        if graph is None:
            graph = _edges_of(self.shape)
            if len(_EDGES) >= 8:
                _EDGES.pop(next(iter(_EDGES)))
            _EDGES[self.shape] = graph
        return graph

    def compute_field(self, bound=math.inf):
        """The cost-to-goal field (cells; ``_FAR`` where unreachable): Dijkstra from the goal
        cell (scipy's compiled ``csgraph.dijkstra``) over the grid's 8-connected graph, the edge
        from n to a costing ``|a - n| w[a]`` (infinite into a lethal cell), so that
        ``D[a] = min_n (D[n] + |a - n| w[a])``, the field of the module docstring, exactly.
        With a finite ``bound`` (cells) Dijkstra stops there: cells past it read ``_FAR``
        (:meth:`_read` fills them in).

        The graph and its edge costs are kept between plans on one grid: only the costs of the
        edges into cells whose weight changed since the last plan are recomputed, in place
        (each cost is the same product either way)."""
        if self._graph is None:
            self._graph = self._edges()
        indptr, dst, length, incoming = self._graph
        gi, gj = self.goal_cell
        w = self.weights()
        w[gi, gj] = 1.0                 # the goal cell itself is always a target
        wf = w.ravel()
        if self._costs is None:
            n = self.shape[0] * self.shape[1]
            self._costs = csr_array((length * wf[dst], dst, indptr), shape=(n, n))
        else:
            changed = np.flatnonzero(wf != self._w.ravel())
            if changed.size:
                k = incoming[changed].ravel()
                k = k[k >= 0]
                self._costs.data[k] = length[k] * wf[dst[k]]
        self._w = w
        self._dijkstra(bound)
        self.replans += 1
        self.stale = False

    def _dijkstra(self, bound):
        gi, gj = self.goal_cell
        dist = dijkstra(self._costs, directed=True, indices=gi * self.shape[1] + gj,
                        limit=bound)
        dist[~np.isfinite(dist)] = _FAR
        self.field = dist.reshape(self.shape)
        self._bound = bound
        self._field_list = None
        self._downhill = {}

    def _read(self, i, j):
        """The field at cell (i, j); past a bound the field is first completed over the whole
        grid (the same plan: the weights and the values below the bound are unchanged, so
        neither the path nor the replan count is)."""
        if self.field[i, j] >= _FAR and self._bound < math.inf:
            self._dijkstra(math.inf)
        return self.field[i, j]

    def descend(self, i, j, limit):
        """Up to ``limit`` cells of the path from cell (i, j) down the field (flat indices):
        from each cell to the neighbour of least ``D[n] + |a - n| w[a]`` (the first of the
        8 neighbours on a tie), while that lowers ``D``."""
        down = self._downhill
        cur = i * self.shape[1] + j
        out = [cur]
        for _ in range(limit):
            nxt = down.get(cur)
            if nxt is None:
                nxt = down[cur] = self._next_cell(cur)
            cur = nxt
            if cur < 0:
                break
            out.append(cur)
        return out

    def _next_cell(self, cur):
        """The next cell of the descent from cell ``cur`` (flat index; -1 at the goal, where no
        neighbour lowers the field, or off the field): the neighbour (i + di, j + dj) on the
        grid of least ``D[n] + |a - n| w[a]``, the first of the 8 on a tie, lethal cells
        counting weight 1. Computed for the cells a descent reaches, once per plan."""
        if self._field_list is None:
            self._field_list = self.field.ravel().tolist()
        field = self._field_list
        ny, nx = self.shape
        i, j = divmod(cur, nx)
        w = float(self._w[i, j])
        if w == math.inf:
            w = 1.0
        best, best_score = -1, math.inf
        if 0 < i < ny - 1 and 0 < j < nx - 1:      # all 8 neighbours on the grid
            for o, ln in self._neighbour_offsets:
                score = field[cur + o] + ln * w
                if score < best_score:
                    best, best_score = cur + o, score
        else:
            for di, dj, ln in _NEIGHBOURS:
                a, b = i + di, j + dj
                if 0 <= a < ny and 0 <= b < nx:
                    score = field[a * nx + b] + ln * w
                    if score < best_score:
                        best, best_score = a * nx + b, score
        if best < 0 or not field[cur] > 0.0 or not field[best] < field[cur]:
            return -1
        return best

    def _start_cell(self, i, j):
        """The robot's cell, or the best reachable cell within 2 cells of it when the robot's
        own cell is lethal (it stands nearer a mark than ``inflation``); None if none.

        A candidate counts only if it is not marked and no marked cell lies on the straight
        step to it (both roundings of the step's midpoint): through a gap between two marks
        of a thin wall the best cell within 2 cells can be on the wall's far side, nearer the
        goal, and the plan then points through the wall."""
        if self._read(i, j) < _FAR:
            return i, j

        def marked(p, q):
            return self.hard[p, q] or self.soft[p, q]

        best, where = _FAR, None
        for di in range(-2, 3):
            for dj in range(-2, 3):
                a, b = i + di, j + dj
                if not (0 <= a < self.shape[0] and 0 <= b < self.shape[1]) or \
                        self.field[a, b] >= _FAR or marked(a, b):
                    continue
                between = {(i + math.floor(di / 2.0), j + math.floor(dj / 2.0)),
                           (i + math.ceil(di / 2.0), j + math.ceil(dj / 2.0))}
                if any(marked(p, q) for p, q in between):
                    continue
                v = self.field[a, b] + math.hypot(di, dj) * 3.0
                if v < best:
                    best, where = v, (a, b)
        return where

    def sense(self, d, range_max, pose, goal):
        """Mark the scan, replan when needed, and return the planned goal direction as a
        *virtual goal* ``(x, y)``: the point at the planned distance along the planned bearing
        (so that the rule base's distance and bearing to it are the plan's), or None when the
        map has no path (the caller then uses the true goal: the boundary fallback)."""
        here = tuple(map(float, pose[:3]))
        if not all(map(math.isfinite, here)):
            return None
        goal = (float(goal[0]), float(goal[1]))
        if not (math.isfinite(goal[0]) and math.isfinite(goal[1])):
            return None
        key = (tuple(np.asarray(d, dtype=float).ravel().tolist()), float(range_max), here, goal)
        if key == self._last_key:
            return self._last_answer      # the same observation again: no second marking
        self._last_key = key
        replans = self.replans
        self._last_answer = self._sense(d, range_max, pose, goal)
        self.replanned = self.replans != replans       # this observation changed the plan
        return self._last_answer

    def _sense(self, d, range_max, pose, goal):
        if self.shape is None:
            self._build(pose, goal)
        if self.goal != goal:
            self.goal = goal
            if self.cell_of(*goal) is None:
                self._build(pose, goal)
            self.stale = True
        here = self.cell_of(pose[0], pose[1])
        if here is None or self.cell_of(*goal) is None:
            return None               # off the grid (a bad pose): nothing marked, no plan
        self.observe(d, range_max, pose)
        if self.no_path:
            return None
        for _ in range(8):
            if self.field is None or self.stale:
                self._plan(here)
            start = self._start_cell(*here) if self.field is not None else None
            if start is None:
                if self._grow(pose, goal):
                    continue
                self.no_path = True
                return None
            look = max(1, int(math.ceil(self.config.lookahead / self.config.cell)))
            local = self.descend(start[0], start[1], look)
            # The descent runs into a cell that is lethal now (marked since the field was
            # computed and off the stored path, so no replan was triggered; the plan's own
            # weights, self._w, do not show it): replan. Found on tuning maze 3, where the plan
            # pointed through a wall and the robot went round a go / follow cycle beside it.
            gi, gj = self.goal_cell
            ahead = [c for c in local[1:] if c != gi * self.shape[1] + gj]  # the goal: a target
            if self._lethal_at(ahead):
                self.stale = True
                continue
            break
        else:
            return None
        return self._virtual_goal(pose, local)

    @property
    def goal_cell(self):
        return self.cell_of(*self.goal)

    def _plan(self, here=None):
        """Replan; bounded (see the module docstring) when the robot's cell ``here`` had a
        value in the previous plan on this grid."""
        bound = math.inf
        if self.bounded and here is not None and self.field is not None and \
                self.field[here] < _FAR:        # (a field is on this grid's kept costs)
            bound = self.bound_factor * float(self.field[here]) + self.bound_margin
        self.compute_field(bound)       # and self._w, the weights it planned with
        self.path, self._path_mask = None, None

    def _grow(self, pose, goal):
        """No path on this grid: double the margin and rebuild (True), unless at max_extent."""
        size = max(self.shape) * self.config.cell
        if size >= self.config.max_extent:
            return False
        self._margin *= 2.0
        self._any_soft = False
        self._build(pose, goal)
        self.stale = True
        return True

    def set_path(self, start):
        """Store the whole path from ``start`` (the replanning trigger checks marks on it)."""
        cells = self.descend(start[0], start[1], 4 * sum(self.shape))
        self.path = cells
        mask = np.zeros(self.shape, dtype=bool)
        mask.ravel()[cells] = True
        self._path_mask = mask

    def _virtual_goal(self, pose, local):
        c = self.config.cell
        if self.path is None:
            i, j = divmod(local[0], self.shape[1])
            self.set_path((i, j))
        tip = local[-1]
        ti, tj = divmod(tip, self.shape[1])
        if self.field[ti, tj] <= 0.0:
            px, py = self.goal
        else:
            px, py = self.centre(ti, tj)
        dx, dy = px - pose[0], py - pose[1]
        reach = math.hypot(dx, dy)
        if reach < 1e-6:
            return self.goal
        planned = reach + self.field[ti, tj] * c
        return (pose[0] + dx / reach * planned, pose[1] + dy / reach * planned)

    def planned_distance(self, point):
        """The field's cost to the goal (m) from ``point``, or None (no plan, off the grid)."""
        if self.field is None:
            return None
        here = self.cell_of(point[0], point[1])
        if here is None or self._read(*here) >= _FAR:
            return None
        return float(self.field[here] * self.config.cell)
