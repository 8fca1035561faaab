"""MLP-RL (paper III.B): a critic's award makes the awarded output a target to attract or repel.

learn(x, award, y): with award +1 the output y produced for x becomes an attractive target (EBP
toward it), with -1 a danger vector (EBPP away from it). The paper's memory: the last awarded
output and its award are kept, and for `memory_steps` (s) further award-free steps the MLP is
trained on the new inputs with that target ("training regime with this target vector during
some s steps"). A new award replaces the memory. Branches: 'award', 'memory', 'idle'.

Note: EBP toward y for the very x that produced y is a no-op (phi = 0 when d == y); attraction
acts on later inputs (memory steps) or when the caller passes a y that differs from the current
output (for instance the output of the previous step, or one changed by exploration).
"""
import numpy as np

from uhlm_ros.models.common import (check_award, check_positive_int, check_vector, nest,
                                    StepInfo, store_params, unnest)
from uhlm_ros.models.mlp import mlp_of
from uhlm_ros.models.state import model_kind, save_model


@model_kind
class MLPRL:
    """MLP trained by EBP/EBPP on the critic's award, with a memory of the last target."""

    _kind = 'MLPRL'

    def __init__(self, n_inputs=15, n_outputs=4, hidden=(10,), rate=0.5, iterations=1,
                 memory_steps=5, ebpp='gaussian-signed', k=1.0, sigma=0.2, clip=0.05,
                 init='jitter', jitter=0.5, presynaptic='output', bias=True, seed=None):
        store_params(self, locals())
        self.memory_steps = check_positive_int('memory_steps', memory_steps, minimum=0)
        self.mlp_ = mlp_of(self, ebpp=True)
        self.memory_target_ = None
        self.memory_award_ = 0
        self.memory_left_ = 0

    def predict(self, x):
        """MLP output for x (vector or batch); no state change."""
        return self.mlp_.forward(x)

    def learn(self, x, award, y=None):
        """One step for the input x judged by `award`; y = the output produced for x."""
        mlp = self.mlp_
        award = check_award(award)
        x = check_vector('x', x, mlp.n_inputs)
        if award != 0:
            y = mlp._forward(x)[-1] if y is None else check_vector('y', y, mlp.n_outputs)
            # the awarded output becomes the (positive or negative) target, kept in memory
            self.memory_target_ = np.array(y, dtype=np.float64)
            self.memory_award_ = award
            self.memory_left_ = self.memory_steps
            branch = 'award'
        elif self.memory_left_ > 0:
            self.memory_left_ -= 1
            branch = 'memory'
        else:
            return StepInfo(branch='idle', memory_left=0)
        if self.memory_award_ > 0:
            mlp._ebp(x, self.memory_target_, mlp.iterations)
            trained = 'ebp'
        else:
            mlp._ebpp(x, self.memory_target_, mlp.iterations)
            trained = 'ebpp'
        return StepInfo(branch=branch, trained=trained, cluster_award=self.memory_award_,
                        memory_left=self.memory_left_)

    def get_params(self):
        """Constructor arguments (JSON-friendly)."""
        params = self.mlp_.get_params()
        params['ebpp'] = params.pop('ebpp_variant')
        params['memory_steps'] = self.memory_steps
        return params

    def _get_state(self):
        state = nest('mlp', self.mlp_._get_state())
        has = self.memory_target_ is not None
        state['memory_target'] = (self.memory_target_ if has else np.zeros(0))
        state['memory_award'] = np.array(self.memory_award_)
        state['memory_left'] = np.array(self.memory_left_)
        return state

    def _set_state(self, state):
        self.mlp_._set_state(unnest('mlp', state))
        target = np.array(state['memory_target'], dtype=np.float64)
        if target.size not in (0, self.mlp_.n_outputs):
            raise ValueError('memory target has %d values' % target.size)
        self.memory_target_ = target if target.size else None
        self.memory_award_ = int(state['memory_award'])
        self.memory_left_ = int(state['memory_left'])

    def save(self, path):
        """Write the model atomically to one versioned .npz file."""
        save_model(self, path)
