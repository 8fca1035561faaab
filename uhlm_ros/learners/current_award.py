"""``mlp_art_rl_current_award``: an earlier improved variant (not the paper's).

MLP-ART-RL whose recognised cluster is trained by EBP/EBPP according to the CURRENT award (the
stored one only when the current award is 0), and whose stored award follows the current one.
It saves the literal model's state (same file kind).
"""
import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.mlp_art_rl import MLPARTRLLearner
from uhlm_ros.models import MLPARTRL
from uhlm_ros.models.common import check_award


class MLPARTRLCurrentAward(MLPARTRL):
    """MLP-ART-RL where the current award (when non-zero) chooses EBP or EBPP for the
    recognised cluster and replaces the award stored with it (not the paper's rule)."""

    def learn(self, x, award, y=None):
        award = check_award(award)
        if award == 0 or self.n_clusters_ == 0:
            return super().learn(x, award, y)
        # Make the winner's stored award the current one before the literal procedure
        # reads it; only a recognised (not created) cluster is then trained.
        yy = self.mlp_._forward(np.asarray(x, dtype=float))[-1] if y is None else \
            np.asarray(y, dtype=float)
        winner, _ = self.art_._nearest(yy)
        saved = None
        if winner >= 0:
            saved = self._awards[winner]
            self._awards[winner] = int(award)
        info = super().learn(x, award, y)
        if winner >= 0 and info.created:
            self._awards[winner] = saved    # not recognised: leave its award alone
        return info


@register('mlp_art_rl_current_award', 'improved variant (not the paper\'s): the current award '
          'decides EBP/EBPP for the recognised cluster')
class MLPARTRLCurrentAwardLearner(MLPARTRLLearner):
    """The current-award variant of MLP-ART-RL."""

    MODEL = MLPARTRLCurrentAward
