"""Semi-MDP transitions: a decision and the discounted awards of the steps until the next one.

Model steps are not consecutive (rule steps come between them), so the interval between two
decisions is one semi-MDP transition: the awards of its k steps are summed discounted,
``R = sum_i gamma^i r_i``, and the next decision completes it with the bootstrap
``gamma^k V(s')`` (an episode end: without it). ``uhlm``, ``rnn_rl``, ``qlearning`` and
``td_falcon`` credit their decisions this way.
"""
import numpy as np

from uhlm_ros.learners.base import check_finite_award


class Transition:
    """One open transition: the decision (its ``state`` as the learner keeps it, the executed
    ``action``) and ``ret``, the discounted sum of the awards of its ``steps`` steps so far.
    An actor-critic also keeps the situation ``cluster``, the actor's ``memo`` of the decision
    and the decision's ``kind``."""

    __slots__ = ('state', 'action', 'ret', 'steps', 'cluster', 'memo', 'kind')

    def __init__(self, state, action, award, cluster=-1, memo=None, kind=None):
        self.state = state
        self.action = action
        self.ret = award
        self.steps = 1
        self.cluster = cluster
        self.memo = memo
        self.kind = kind

    def add(self, award, gamma):
        """The award of one more step: R += gamma^k r, k += 1."""
        self.ret += float(gamma) ** self.steps * award
        self.steps += 1


class OneTransition:
    """Mixin of a learner with at most one open transition (``_pending``), which its
    ``_complete(next)`` closes (``next`` None: terminal) at the next decision or episode end.
    The learner has a ``semi_mdp`` parameter and gives its discount by ``_discount()``."""

    _pending = None

    def _judged(self, y):
        """The executed action (argmax ``y``) of the judged step, after completing a transition
        still open (two judged steps with no decision between) as terminal."""
        if y is None:
            raise ValueError('%s needs the outputs y of the judged step' % self.name)
        if self._pending is not None:
            self._complete(None)
        return int(np.argmax(y))

    def award_only(self, award):
        """A rule step's award enters the open transition (semi-MDP credit on)."""
        if self._pending is not None and self.semi_mdp:
            self._pending.add(check_finite_award(award), self._discount())

    def end_episode(self):
        """Complete a waiting transition as terminal (no next state)."""
        if self._pending is not None:
            self._complete(None)
