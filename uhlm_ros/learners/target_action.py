"""``mlp_target_action``: an earlier improved variant (not the paper's).

A plain MLP (no ART, memory or punishment) trained by EBP toward the one-hot vector of the
action taken on +1 (the literal ``mlp`` target, the produced output itself, teaches nothing).
It saves the plain MLP's state (same file kind).
"""
import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.mlp import PlainMLP
from uhlm_ros.models import PlainMLPLearner, StepInfo
from uhlm_ros.models.common import check_award


class PlainMLPTargetAction(PlainMLPLearner):
    """Plain MLP: on +1, EBP toward the one-hot vector of the action taken."""

    def learn(self, x, award, y=None):
        award = check_award(award)
        if award != 1:
            return StepInfo(branch='idle')
        x = np.asarray(x, dtype=float)
        y = self.mlp_._forward(x)[-1] if y is None else np.asarray(y, dtype=float)
        target = np.zeros(self.mlp_.n_outputs)
        target[int(np.argmax(y))] = 1.0
        self.mlp_._ebp(x, target, self.mlp_.iterations)
        return StepInfo(branch='ebp', trained='ebp')


@register('mlp_target_action', 'improved variant (not the paper\'s): plain MLP trained toward '
          'the one-hot taken action on +1')
class PlainMLPTargetActionLearner(PlainMLP):
    """The target-action variant of the plain MLP."""

    MODEL = PlainMLPTargetAction
