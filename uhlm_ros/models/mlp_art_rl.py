"""MLP-ART-RL (paper III.B): MLP with EBP/EBPP, ART-2 memory of awarded outputs, adaptive r.

ART-2 works in the MLP's OUTPUT space: its input is the output vector y produced for x, and each
cluster centre is a remembered attractive (award +1) or repulsive (award -1, "danger") output
vector. `learn(x, award, y)` runs the paper's "procedure processing input vector" once, in the
paper's order:

    d = min distance from y to the centres (computed once, before anything changes)
    if d > r:
        if the previous learn() created a cluster with the same award:  r = d ('r-prev-created')
        elif award != 0:                         create cluster centre=y, award ('created')
        else:                                    r = d                   ('r-no-award')
    if d <= r:                                   (re-tested after the block above)
        update the winner's centre (ART-2 step 5); its stored award chooses
        EBP toward the new centre (+1) or EBPP away from it (-1)       ('recognized' if r was
                                                                          not changed above)

Corner cases decided here (the paper is silent):
  - No cluster yet: d = +inf. An award creates the first cluster ('created'); with award 0,
    "r = d" would make r infinite and capture everything forever, so r is left unchanged and
    nothing happens ('idle-empty').
  - "award or punishment is detected" means award != 0.
  - "in previous step new cluster was created with same award": the immediately preceding
    learn() call created a cluster, and its award equals the current award (award 0 never
    matches, a cluster is only created with +-1).
  - A freshly created cluster is not trained on in the same call: d was computed before the
    creation and is still > r (the paper computes "outputs of ART-2" once at the top).
  - Once r = d, "d <= r" holds exactly (same float), so the nearest cluster is recognised in
    the same call, as section IV explains ("this provides recognition of this cluster").
  - The stored award of the recognised cluster, not the current award, chooses EBP or EBPP.
  - r only ever changes to a distance larger than itself, so it never decreases.
  - max_clusters (optional): when full, the create branch sets r = d instead, so the nearest
    cluster is recognised ('r-cap').

The delay note ("outputs of MLP must be obtained in previous step"): the caller passes the x
(and the y actually produced) of the step the award judges; learn() never assumes the award is
about the current sensor input.
"""
import numpy as np

from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.common import (
    check_award, check_positive_int, check_real, check_vector, nest, part_property, StepInfo,
    store_params, unnest)
from uhlm_ros.models.mlp import mlp_of
from uhlm_ros.models.state import model_kind, save_model

BRANCHES = ('idle-empty', 'created', 'r-prev-created', 'r-no-award', 'r-cap', 'recognized')


@model_kind
class MLPARTRL:
    """MLP-ART-RL learner (see module docstring for the procedure and its branches)."""

    _kind = 'MLPARTRL'

    def __init__(self, n_inputs=15, n_outputs=4, hidden=(10,), vigilance=0.01, rate=0.5,
                 iterations=1, ebpp='gaussian-signed', k=1.0, sigma=0.2, clip=0.05,
                 init='jitter', jitter=0.5, presynaptic='output', bias=True,
                 max_clusters=None, seed=None):
        store_params(self, locals())
        self.vigilance = check_real('vigilance', vigilance, minimum=0.0)
        if max_clusters is not None:
            self.max_clusters = max_clusters = check_positive_int('max_clusters', max_clusters)
        self.mlp_ = mlp_of(self, ebpp=True)
        self.art_ = ART2(self.mlp_.n_outputs, vigilance=self.vigilance,
                         max_clusters=max_clusters)
        self._awards = []
        self._r = self.vigilance
        self.last_created_award_ = 0

    # -- learned state -------------------------------------------------------------------
    n_clusters_ = part_property('art_', 'n_clusters_', "ART-2's clusters so far.")

    @property
    def vigilance_(self):
        """The adaptive vigilance threshold r."""
        return self._r

    @property
    def cluster_awards_(self):
        """Award (+1 / -1) stored with each cluster."""
        return np.array(self._awards, dtype=np.int64)

    cluster_centers_ = part_property('art_', 'cluster_centers_', "ART-2's centres.")

    # -- operation -----------------------------------------------------------------------
    def predict(self, x):
        """MLP output for x (vector or batch); no state change."""
        return self.mlp_.forward(x)

    def learn(self, x, award, y=None):
        """Run the procedure for input x judged by `award`; y = output produced for x."""
        mlp = self.mlp_
        art = self.art_
        award = check_award(award)
        x = check_vector('x', x, mlp.n_inputs)
        if y is None:
            y = mlp._forward(x)[-1]
        else:
            y = check_vector('y', y, mlp.n_outputs)
        # ART-2 outputs: distances between y and the centres; minimal one and its cluster
        winner, dist = art._nearest(y)
        r = self._r
        branch = 'recognized'
        created = False
        if dist > r:
            if winner >= 0 and self.last_created_award_ != 0 \
                    and award == self.last_created_award_:
                r = dist
                branch = 'r-prev-created'
            elif award != 0:
                if art.full_:
                    r = dist
                    branch = 'r-cap'
                else:
                    # target output of MLP = actual output; new record = new cluster + award
                    winner = art._add(y)
                    self._awards.append(award)
                    created = True
                    branch = 'created'
            elif winner >= 0:
                r = dist
                branch = 'r-no-award'
            else:
                branch = 'idle-empty'
        self._r = r
        self.last_created_award_ = award if created else 0
        trained = None
        cluster_award = award if created else 0
        if not created and winner >= 0 and dist <= r:
            center = art._update(winner, y)
            cluster_award = self._awards[winner]
            if cluster_award > 0:
                mlp._ebp(x, center, mlp.iterations)
                trained = 'ebp'
            else:
                mlp._ebpp(x, center, mlp.iterations)
                trained = 'ebpp'
        return StepInfo(branch=branch, created=created, cluster=winner,
                        cluster_award=cluster_award, trained=trained, vigilance=r,
                        distance=dist)

    # -- persistence ---------------------------------------------------------------------
    def get_params(self):
        """Constructor arguments (JSON-friendly)."""
        params = self.mlp_.get_params()
        params['ebpp'] = params.pop('ebpp_variant')
        params['vigilance'] = self.vigilance
        params['max_clusters'] = self.max_clusters
        return params

    def _get_state(self):
        state = nest('mlp', self.mlp_._get_state())
        state.update(nest('art', self.art_._get_state()))
        state['awards'] = self.cluster_awards_
        state['r'] = np.array(self._r)
        state['last_created_award'] = np.array(self.last_created_award_)
        return state

    def _set_state(self, state):
        self.mlp_._set_state(unnest('mlp', state))
        self.art_._set_state(unnest('art', state))
        awards = [int(a) for a in state['awards']]
        if len(awards) != self.art_.n_clusters_ or any(a not in (-1, 1) for a in awards):
            raise ValueError('cluster awards do not match the clusters')
        self._awards = awards
        self._r = float(state['r'])
        self.last_created_award_ = int(state['last_created_award'])

    def save(self, path):
        """Write the model atomically to one versioned .npz file."""
        save_model(self, path)
