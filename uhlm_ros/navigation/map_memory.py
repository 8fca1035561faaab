"""The map memory: obstacle points remembered across episodes, a model of the world the map owns.

The map rule base (``rules: map``, :mod:`uhlm_ros.navigation.episode_map`) plans every episode
on a map that starts empty, so every episode pays its first exploration again. With
``map.memory`` on (a departure from the paper, whose learner maps situations to actions and
keeps no model of the world), the agent hands the memory, at the end of each episode of a run
that is not frozen, the beam end points the episode map marked (:meth:`MapMemory.learn`). An
ART-2 (the paper's section III.A clusterer: Euclidean winner, radius ``radius``, running-mean
centres, at most ``max_points`` clusters) clusters them by position, so each centre is the mean
of the readings of one spot of wall: sensor noise averages out and the count is bounded. Before
the next episode the agent starts the map from the centres (:meth:`MapMemory.points`,
:meth:`~uhlm_ros.navigation.episode_map.EpisodeMap.set_prior`): a learned model of the world
that the map's planner (Dijkstra on the grid) plans on, as in Dyna (Sutton 1990). In a static
world the centres are obstacles and the map stays complete. The memory is in the
odom frame, right while that frame is fixed across episodes (the sim's is).

A world that changes (a door that opens, an obstacle that moved) makes a remembered point
wrong, and a memory that never forgets would keep the old wall for ever. So the episode map
counts, for each cell marked only by remembered points, the observations whose beams pass
through it; after ``map.memory_forget`` of them (3) with no beam ending there in the episode,
the cell is cleared at once (the planner replans through it) and its points are dropped from
the memory at the episode's end (:meth:`MapMemory.forget`,
:meth:`~uhlm_ros.navigation.episode_map.EpisodeMap.forgotten_prior`). A beam that ends in such
a cell (a return) makes it the episode's own mark, never forgotten in that episode.
``map.memory_forget: 0`` is the memory that never forgets. A frozen run
(:class:`~uhlm_ros.learners.wrappers.FrozenLearner`) uses the memory and adds nothing to it.

The memory is saved with the run's state, in the learner's file: :func:`memory_arrays` gives
the optional entries ``map_memory.centers`` and ``map_memory.counts`` that whoever saves the run
state stores beside the learner's own (``Learner.save(path, extra)``); :func:`read_memory` reads
them back, or, from a file written when the memory lived inside the learner, its
``learned.memory.*`` entries. A file with neither loads an empty memory.

Pure (numpy only, no rclpy).
"""
import math

import numpy as np

from uhlm_ros.learners.base import LearnerFileError, read_arrays
from uhlm_ros.models import ART2

PREFIX = 'map_memory.'
# Where files written when the memory was part of the learner's state hold it.
LEARNER_PREFIX = 'learned.memory.'


def check_memory(radius, max_points):
    """ValueError naming a bad map memory parameter."""
    try:
        r = float(radius)
    except (TypeError, ValueError):
        r = math.nan
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError('map.memory_radius must be finite and > 0, got %r' % (radius,))
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or \
            max_points < 1:
        raise ValueError('map.memory_max must be an integer >= 1, got %r' % (max_points,))


class MapMemory:
    """Obstacle points of earlier episodes' maps, clustered by an ART-2 (module docstring)."""

    def __init__(self, radius=0.1, max_points=20000):
        check_memory(radius, max_points)
        self.radius = radius
        self.max_points = max_points
        self.art_ = ART2(2, vigilance=float(radius), max_clusters=int(max_points))

    @property
    def n_points_(self):
        """Remembered obstacle points (cluster centres)."""
        return self.art_.n_clusters_

    def learn(self, points):
        """Present the beam end points (N x 2, odom frame) an episode map marked: each is a new
        centre beyond ``radius`` of every centre, else part of the running mean of the nearest
        (sensor noise averages out). Rows that are not finite are dropped; another shape is
        refused. Returns the number of points presented."""
        pts = np.asarray(points, dtype=float)
        if pts.size == 0:
            return 0
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError('marks must be N x 2, got shape %s' % (pts.shape,))
        pts = pts[np.isfinite(pts).all(axis=1)]
        self._present(pts)
        return len(pts)

    def _present(self, pts):
        """``ART2.present`` of each row of ``pts`` in turn, with the winner searched among the
        centres near the point only: a point is captured when its nearest centre lies within
        ``radius``, and every such centre lies in the ``radius``-sided buckets that the square
        of side ``2 radius`` around the point touches, so the nearest of those (the first index
        on a tie, as ``argmin``) is the ART-2's winner whenever it captures. Distances and
        updates are ART-2's own arithmetic (``(w_x - y_x)^2 + (w_y - y_y)^2``; ``w += (y - w)
        / (1 + N)``) on the centres held as floats meanwhile, written back at the end. Once the
        ART-2 would be full the nearest of all captures, so the rest go through ``present``
        itself. The same centres and counts as presenting each point, faster: ART-2 compares
        each point with every centre."""
        art = self.art_
        vigilance = art.vigilance
        if not vigilance > 0.0:
            for p in pts:
                art.present(p)
            return
        size = vigilance
        reach = vigilance * (1.0 + 1e-9)   # beyond the rounding of any distance <= vigilance
        n0 = art.n_clusters_
        cap = art.max_clusters
        centres = art._centers[:n0].tolist()
        counts = art._counts[:n0].tolist()
        buckets, keys = {}, []
        for m, (cx, cy) in enumerate(centres):
            key = (math.floor(cx / size), math.floor(cy / size))
            keys.append(key)
            buckets.setdefault(key, []).append(m)
        rows = pts.tolist()
        for k, (x, y) in enumerate(rows):
            if cap is not None and len(centres) >= cap:
                break
            best, best_d2 = -1, math.inf
            band = range(math.floor((y - reach) / size), math.floor((y + reach) / size) + 1)
            for kx in range(math.floor((x - reach) / size), math.floor((x + reach) / size) + 1):
                for ky in band:
                    for m in buckets.get((kx, ky), ()):
                        cx, cy = centres[m]
                        dx, dy = cx - x, cy - y
                        d2 = dx * dx + dy * dy
                        if d2 < best_d2 or (d2 == best_d2 and m < best):
                            best, best_d2 = m, d2
            if best < 0 or math.sqrt(best_d2) > vigilance:
                m = len(centres)
                centres.append([x, y])
                counts.append(1)
                keys.append(None)
            else:
                m = best
                cx, cy = centres[m]
                n = 1.0 + counts[m]
                cx, cy = cx + (x - cx) / n, cy + (y - cy) / n
                centres[m] = [cx, cy]
                counts[m] += 1
            key = (math.floor(centres[m][0] / size), math.floor(centres[m][1] / size))
            if key != keys[m]:
                if keys[m] is not None:
                    buckets[keys[m]].remove(m)
                keys[m] = key
                buckets.setdefault(key, []).append(m)
        else:
            k = len(rows)
        for c in centres[n0:]:
            art._add(np.array(c))
        n = art.n_clusters_
        if n:
            art._centers[:n] = centres
            art._counts[:n] = counts
        for p in pts[k:]:
            art.present(p)

    def forget(self, indices):
        """Drop the remembered points at ``indices`` (into :meth:`points`: the prior an
        episode started from, whose map found them gone, ``map.memory_forget``). Returns the
        number dropped; indices out of range are ignored."""
        idx = np.asarray(indices, dtype=np.int64).ravel()
        n = self.art_.n_clusters_
        idx = np.unique(idx[(idx >= 0) & (idx < n)])
        if idx.size == 0:
            return 0
        state = self.art_._get_state()
        keep = np.ones(n, dtype=bool)
        keep[idx] = False
        self.art_._set_state({k: np.asarray(v)[keep] for k, v in state.items()})
        return int(idx.size)

    def points(self):
        """The remembered obstacle points (N x 2, a copy), or None when nothing is remembered."""
        if self.art_.n_clusters_ == 0:
            return None
        return self.art_.cluster_centers_


def memory_arrays(memory):
    """The entries of ``memory`` in a run-state file ({} when it remembers nothing)."""
    if memory.n_points_ == 0:
        return {}
    return {PREFIX + k: np.asarray(v) for k, v in memory.art_._get_state().items()}


def read_memory(path, memory):
    """Fill ``memory`` from the run-state file ``path`` (its ``map_memory.*`` entries, else the
    ``learned.memory.*`` of a file from when the learner held the memory; neither: left
    empty). Returns the number of points read. LearnerFileError (a ValueError) naming the file
    when it cannot be read or its memory is inconsistent or not finite."""
    arrays = read_arrays(path)
    for prefix in (PREFIX, LEARNER_PREFIX):
        state = {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}
        if state:
            break
    else:
        return 0
    try:
        centers = np.asarray(state.get('centers', []), dtype=float)
    except (TypeError, ValueError):
        centers = np.array([math.nan])
    if not np.isfinite(centers).all():
        raise LearnerFileError(path, 'map memory centres are not finite')
    try:
        memory.art_._set_state(state)
    except (KeyError, TypeError, ValueError) as exc:
        raise LearnerFileError(path, 'inconsistent map memory: %s' % (exc,)) from None
    return memory.n_points_


__all__ = ['LEARNER_PREFIX', 'MapMemory', 'PREFIX', 'check_memory', 'memory_arrays',
           'read_memory']
