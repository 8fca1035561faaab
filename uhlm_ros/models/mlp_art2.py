"""MLP-ART2 (paper III.A, steps 1-6): an unsupervised teacher (ART-2) trains the MLP by EBP.

Per pattern x (partial_fit): y = MLP(x) (step 2); the teacher either creates a cluster from y
(steps 3-4, no EBP: the pattern is not "captured") or captures y, moves the winner's centre
(step 5) and returns the new centre, which is the EBP target for a few iterations. fit() is the
step-6 loop over a data set. Any Teacher (teacher.py) can replace ART-2.
"""
import copy

import numpy as np

from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.common import (check_batch, check_positive_int, check_vector,
                                    part_property, store_params)
from uhlm_ros.models.mlp import mlp_args, mlp_of, MLPState
from uhlm_ros.models.state import model_kind, save_model
from uhlm_ros.models.teacher import Teacher


@model_kind
class MLPART2(MLPState):
    """MLP whose outputs are clustered by a teacher that also provides its EBP targets."""

    _kind = 'MLPART2'

    def __init__(self, n_inputs, n_outputs, hidden=(8,), vigilance=0.1, rate=0.5, iterations=1,
                 init='jitter', jitter=0.5, presynaptic='output', bias=True, max_clusters=None,
                 teacher=None, seed=None):
        if teacher is not None and not isinstance(teacher, Teacher):
            raise ValueError('teacher must implement uhlm_ros.models.teacher.Teacher')
        store_params(self, locals())
        # III.A step 1: MLP weights 1/n (+ jitter by default), no ART-2 output neuron yet
        self.mlp_ = mlp_of(self)
        if teacher is None:
            self.teacher_ = ART2(self.mlp_.n_outputs, vigilance=vigilance,
                                 max_clusters=max_clusters)
        else:
            if teacher.n_features != self.mlp_.n_outputs:
                raise ValueError('teacher has %d features, the MLP %d outputs'
                                 % (teacher.n_features, self.mlp_.n_outputs))
            self.teacher_ = copy.deepcopy(teacher)

    n_clusters_ = part_property('teacher_', 'n_clusters_', "The teacher's clusters so far.")
    cluster_centers_ = part_property('teacher_', 'cluster_centers_', "The teacher's centres.")

    def partial_fit(self, x):
        """Steps 2-5 for one pattern; returns the teacher's TeacherOutcome."""
        x = check_vector('x', x, self.mlp_.n_inputs)
        y = self.mlp_._forward(x)[-1]                      # step 2: outputs of the MLP
        outcome = self.teacher_.present(y)                 # steps 3-5 in the teacher
        if outcome.target is not None:
            # step 5: EBP toward the winner's new centre, only when captured
            self.mlp_._ebp(x, np.asarray(outcome.target, dtype=np.float64),
                           self.mlp_.iterations)
        return outcome

    def fit(self, patterns, epochs=1):
        """Step 6: present every pattern in order, `epochs` times; returns self."""
        arr, _ = check_batch('patterns', patterns, self.mlp_.n_inputs)
        for _ in range(check_positive_int('epochs', epochs)):
            for x in arr:
                self.partial_fit(x)
        return self

    def transform(self, patterns):
        """MLP outputs (the secondary features); no state change."""
        return self.mlp_.forward(patterns)

    def predict(self, patterns):
        """Nearest-cluster index for a pattern or a batch (-1 if none); no state change."""
        out = self.mlp_.forward(patterns)
        if out.ndim == 1:
            return self.teacher_.assign(out)
        return np.array([self.teacher_.assign(y) for y in out], dtype=np.int64)

    def get_params(self):
        """Constructor arguments (the teacher is stored separately in model files)."""
        params = mlp_args(self.mlp_)
        params.update(vigilance=float(self.vigilance), max_clusters=self.max_clusters,
                      teacher=True)
        return params

    def save(self, path):
        """Write the model and its teacher atomically to one versioned .npz file."""
        save_model(self, path)
