"""ART-2 as the UHLM teacher (paper III.A, steps 3-5): incremental clustering with radius R.

Counting convention: a cluster is created from one pattern and its count starts at 1 (the
creating pattern counts as its first recognised vector), so N_m in
w_m += (y - w_m) / (1 + N_m) is the number of patterns the cluster holds before this one and
every centre is the running mean of the patterns it has captured.

Vigilance: a pattern is captured when its distance to the winner is <= R (the paper says "more
than R" creates and "less than R" updates; equality is taken as captured, as in the "<= r" of
the MLP-ART-RL pseudo-code). With max_clusters set and reached, the nearest cluster captures
the pattern whatever the distance (outcome.created is False and the centre is updated).

Storage: centres live in a capacity-doubling array (adding a cluster is amortised O(1)); the
distances to all centres are one vectorised pass over preallocated buffers.
"""
import math

import numpy as np

from uhlm_ros.models.common import check_positive_int, check_real, check_vector
from uhlm_ros.models.state import model_kind
from uhlm_ros.models.teacher import Teacher, TeacherOutcome


@model_kind
class ART2(Teacher):
    """ART-2 clusterer: Euclidean winner, vigilance radius R, running-mean centre update."""

    _kind = 'ART2'

    def __init__(self, n_features, vigilance=0.1, max_clusters=None, capacity=16):
        self.n_features = check_positive_int('n_features', n_features)
        self.vigilance = check_real('vigilance', vigilance, minimum=0.0)
        if max_clusters is not None:
            max_clusters = check_positive_int('max_clusters', max_clusters)
        self.max_clusters = max_clusters
        self.capacity = check_positive_int('capacity', capacity)
        self._allocate(self.capacity)
        self._n = 0

    def _allocate(self, capacity):
        self._centers = np.zeros((capacity, self.n_features))
        self._counts = np.zeros(capacity, dtype=np.int64)
        self._diff = np.empty((capacity, self.n_features))
        self._d2 = np.empty(capacity)
        self._ones = np.ones(self.n_features)

    def _grow(self):
        old_c, old_n = self._centers, self._counts
        self._allocate(2 * old_c.shape[0])
        self._centers[:self._n] = old_c[:self._n]
        self._counts[:self._n] = old_n[:self._n]

    # -- learned state -------------------------------------------------------------------
    @property
    def n_clusters_(self):
        return self._n

    @property
    def cluster_centers_(self):
        return self._centers[:self._n].copy()

    @property
    def counts_(self):
        """Copy of the number of patterns each cluster has captured (creation counts 1)."""
        return self._counts[:self._n].copy()

    @property
    def full_(self):
        """True when max_clusters is set and reached."""
        return self.max_clusters is not None and self._n >= self.max_clusters

    # -- operations ----------------------------------------------------------------------
    def _nearest(self, y):
        """Winner index and distance for a checked vector y (no validation, no allocation)."""
        n = self._n
        if n == 0:
            return -1, math.inf
        diff = self._diff[:n]
        d2 = self._d2[:n]
        # III.A step 4: d_j = sqrt(sum_i (y_i - w_ij)^2), winner = argmin_j d_j
        np.subtract(self._centers[:n], y, out=diff)
        np.multiply(diff, diff, out=diff)
        np.dot(diff, self._ones, out=d2)
        i = int(d2.argmin())
        return i, math.sqrt(d2[i])

    def nearest(self, y):
        return self._nearest(check_vector('y', y, self.n_features))

    def distances(self, y):
        """Euclidean distances from y to every centre (a new array); no state change."""
        y = check_vector('y', y, self.n_features)
        diff = self._centers[:self._n] - y
        return np.sqrt(np.einsum('ij,ij->i', diff, diff))

    def add_cluster(self, center):
        """Create a cluster with the given centre and count 1; return its index."""
        center = check_vector('center', center, self.n_features)
        return self._add(center)

    def _add(self, center):
        if self.full_:
            raise ValueError('ART-2 is full (max_clusters=%d)' % self.max_clusters)
        if self._n == self._centers.shape[0]:
            self._grow()
        m = self._n
        # III.A step 3: the new output neuron's weights are the ART-2 input
        self._centers[m] = center
        self._counts[m] = 1
        self._n += 1
        return m

    def _update(self, m, y):
        """Move centre m toward y; return the centre row (a view)."""
        w = self._centers[m]
        # III.A step 5: w_im = w_im + (y_i - w_im) / (1 + N_m), N_m recognised before
        w += (y - w) / (1.0 + self._counts[m])
        self._counts[m] += 1
        return w

    def update(self, m, y):
        """Apply the step-5 update of cluster m with pattern y; return a copy of the centre."""
        y = check_vector('y', y, self.n_features)
        if not 0 <= m < self._n:
            raise ValueError('cluster index %r out of range [0, %d)' % (m, self._n))
        return self._update(int(m), y).copy()

    def present(self, y):
        y = check_vector('y', y, self.n_features)
        m, dist = self._nearest(y)
        if m < 0 or (dist > self.vigilance and not self.full_):
            return TeacherOutcome(cluster=self._add(y), created=True, distance=dist, target=None)
        return TeacherOutcome(cluster=m, created=False, distance=dist,
                              target=self._update(m, y).copy())

    # -- persistence ---------------------------------------------------------------------
    def get_params(self):
        """Constructor arguments."""
        return {'n_features': self.n_features, 'vigilance': self.vigilance,
                'max_clusters': self.max_clusters, 'capacity': self.capacity}

    def _get_state(self):
        return {'centers': self._centers[:self._n], 'counts': self._counts[:self._n]}

    def _set_state(self, state):
        centers = np.asarray(state['centers'], dtype=np.float64)
        counts = np.asarray(state['counts'], dtype=np.int64)
        if centers.ndim != 2 or centers.shape[1] != self.n_features:
            raise ValueError('ART-2 centres have shape %s, expected (n, %d)'
                             % (centers.shape, self.n_features))
        if counts.shape != (centers.shape[0],):
            raise ValueError('ART-2 counts do not match the centres')
        n = centers.shape[0]
        capacity = self.capacity
        while capacity < n:
            capacity *= 2
        self._allocate(capacity)
        self._centers[:n] = centers
        self._counts[:n] = counts
        self._n = n
