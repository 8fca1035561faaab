"""The teacher interface of the UHLM (paper section II: model 2 teaches model 1).

A teacher clusters the MLP's outputs and, for a pattern it captures, returns the desired MLP
output (the winner's updated centre). ART-2 (art2.ART2) is the paper's teacher; SOMTeacher is a
second, tiny implementation (a fixed-size 1-D Kohonen chain, in the spirit of the MLP-SOM the
paper's conclusion proposes) that proves any clusterer with this interface can stand in.
"""
import abc
from dataclasses import dataclass
import math

import numpy as np

from uhlm_ros.models.common import check_positive_int, check_real, check_vector
from uhlm_ros.models.state import model_kind


@dataclass(frozen=True)
class TeacherOutcome:
    """Result of presenting one pattern to a teacher.

    cluster: winner (or newly created) cluster index. created: a cluster was created for this
    pattern (the MLP is then not trained). distance: distance from the pattern to the nearest
    centre before the update (inf if there was none). target: the winner's updated centre, the
    EBP target, or None when the pattern was not captured by a known cluster.
    """

    cluster: int
    created: bool
    distance: float
    target: object


class Teacher(abc.ABC):
    """Unsupervised model 2 of the UHLM: clusters MLP outputs and gives EBP targets."""

    n_features: int

    @property
    @abc.abstractmethod
    def n_clusters_(self):
        """Number of clusters (output neurons) so far."""

    @property
    @abc.abstractmethod
    def cluster_centers_(self):
        """Copy of the (n_clusters_, n_features) array of centres."""

    @abc.abstractmethod
    def nearest(self, y):
        """(index, distance) of the nearest centre to y, (-1, inf) without clusters; no change."""

    @abc.abstractmethod
    def present(self, y):
        """Learn from one pattern y; return a TeacherOutcome."""

    def assign(self, y):
        """Index of the nearest cluster (-1 if none); no state change."""
        return self.nearest(y)[0]


@model_kind
class SOMTeacher(Teacher):
    """Fixed-size online Kohonen chain: n_units centres on a line, Gaussian neighbourhood.

    The first n_units patterns seed the units (created=True, no EBP); afterwards every pattern
    is captured by its nearest unit, which with its chain neighbours moves toward the pattern:
    w_u += rate * exp(-(u - m)^2 / (2 s^2)) * (y - w_u). The winner's new centre is the target.
    """

    _kind = 'SOMTeacher'

    def __init__(self, n_features, n_units=8, rate=0.3, neighbourhood=1.0):
        self.n_features = check_positive_int('n_features', n_features)
        self.n_units = check_positive_int('n_units', n_units)
        self.rate = check_real('rate', rate, minimum=0.0)
        if self.rate > 1.0:
            raise ValueError('rate must be <= 1, got %g' % self.rate)
        self.neighbourhood = check_real('neighbourhood', neighbourhood, minimum=0.0, strict=True)
        self.centers_ = np.zeros((self.n_units, self.n_features))
        self.counts_ = np.zeros(self.n_units, dtype=np.int64)
        self.n_seeded_ = 0

    @property
    def n_clusters_(self):
        return self.n_seeded_

    @property
    def cluster_centers_(self):
        return self.centers_[:self.n_seeded_].copy()

    def nearest(self, y):
        y = check_vector('y', y, self.n_features)
        if self.n_seeded_ == 0:
            return -1, math.inf
        diff = self.centers_[:self.n_seeded_] - y
        d2 = np.einsum('ij,ij->i', diff, diff)
        i = int(np.argmin(d2))
        return i, math.sqrt(d2[i])

    def present(self, y):
        y = check_vector('y', y, self.n_features)
        i, dist = self.nearest(y)
        if self.n_seeded_ < self.n_units:
            m = self.n_seeded_
            self.centers_[m] = y
            self.counts_[m] = 1
            self.n_seeded_ += 1
            return TeacherOutcome(cluster=m, created=True, distance=dist, target=None)
        units = np.arange(self.n_units)
        h = np.exp(-((units - i) ** 2) / (2.0 * self.neighbourhood ** 2))
        self.centers_ += (self.rate * h)[:, None] * (y - self.centers_)
        self.counts_[i] += 1
        return TeacherOutcome(cluster=i, created=False, distance=dist,
                              target=self.centers_[i].copy())

    def get_params(self):
        """Constructor arguments."""
        return {'n_features': self.n_features, 'n_units': self.n_units, 'rate': self.rate,
                'neighbourhood': self.neighbourhood}

    def _get_state(self):
        return {'centers': self.centers_, 'counts': self.counts_,
                'n_seeded': np.array(self.n_seeded_)}

    def _set_state(self, state):
        if state['centers'].shape != self.centers_.shape:
            raise ValueError('SOM centres have shape %s, expected %s'
                             % (state['centers'].shape, self.centers_.shape))
        self.centers_ = np.array(state['centers'], dtype=np.float64)
        self.counts_ = np.array(state['counts'], dtype=np.int64)
        self.n_seeded_ = int(state['n_seeded'])
