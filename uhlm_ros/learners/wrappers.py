"""Learners that act through another learner: the forwarding base and the frozen learner.

A wrapper gets the learner interface (:class:`~uhlm_ros.learners.base.Learner`) by inheritance:
:class:`LearnerWrapper` forwards every method and property of it to ``inner``, and a subclass
overrides only what it changes. Each wrapper class names in ``INHERITS`` the parts of the
interface it deliberately takes unchanged from its base, so a part added to the interface and
handled by neither fails ``test/test_learners_protocol.py`` (a frozen learner once ran the rule
base because one hook was not forwarded by hand).
"""
from uhlm_ros.learners.base import Learner


class LearnerWrapper(Learner):
    """A learner that is ``inner`` in every respect: each part of the interface is forwarded.

    Not forwarded (``INHERITS``): ``PARAMS``, ``PARTS`` and the class-level constructors
    ``param_defaults`` / ``from_arrays``, which describe and build a learner of one registered
    class, not the wrapped instance.
    """

    INHERITS = ('PARAMS', 'PARTS', 'from_arrays', 'param_defaults')

    def __init__(self, inner):
        self.inner = inner

    # -- who it is -----------------------------------------------------------------------------
    @property
    def name(self):
        return self.inner.name

    @property
    def label(self):
        return self.inner.label

    @property
    def learns(self):
        return self.inner.learns

    # -- parameters and state ------------------------------------------------------------------
    def get_params(self, deep=False):
        return self.inner.get_params(deep)

    def set_params(self, **params):
        self.inner.set_params(**params)
        return self

    def reset(self):
        self.inner.reset()

    def save(self, path, extra=None):
        self.inner.save(path, extra)

    # -- a model-zone decision -----------------------------------------------------------------
    def note_decision(self, kind, default):
        self.inner.note_decision(kind, default)

    def note_place(self, pose, goal):
        self.inner.note_place(pose, goal)

    def predict(self, x):
        return self.inner.predict(x)

    def learn(self, x, award, y=None):
        return self.inner.learn(x, award, y)

    def award_only(self, award):
        self.inner.award_only(award)

    @property
    def wants_rule_awards(self):
        return self.inner.wants_rule_awards

    def end_episode(self):
        self.inner.end_episode()

    # -- wrapping ------------------------------------------------------------------------------
    @property
    def frozen(self):
        return self.inner.frozen

    @property
    def unwrapped(self):
        return self.inner.unwrapped

    # -- a frozen run ---------------------------------------------------------------------------
    @property
    def explore(self):
        return self.inner.explore

    @explore.setter
    def explore(self, value):
        self.inner.explore = value

    def needs_new_cluster(self, x, award, y):
        return self.inner.needs_new_cluster(x, award, y)

    # -- what the controller shows ---------------------------------------------------------------
    @property
    def n_clusters(self):
        return self.inner.n_clusters

    @property
    def vigilance_(self):
        return self.inner.vigilance_


class FrozenLearner(LearnerWrapper):
    """A learner that acts like ``inner`` but learns nothing (the paper's 'learned robot').

    Changed from ``inner``: it ``learns`` nothing (the agent keeps no records), ``learn`` and
    ``award_only`` do nothing and no rule step's award is waited for; ``end_episode`` reaches
    only a learner that learns nothing anyway (Q-learning would complete an update there); it is
    ``frozen``, so the agent's map memory is used, read only, and not added to. Everything else
    (``INHERITS``) acts as ``inner`` does.
    """

    INHERITS = ('PARAMS', 'PARTS', 'explore', 'from_arrays', 'get_params', 'label',
                'n_clusters', 'name', 'needs_new_cluster', 'note_decision', 'note_place',
                'param_defaults', 'predict', 'reset', 'save', 'set_params', 'unwrapped',
                'vigilance_')

    @property
    def learns(self):
        return False

    def learn(self, x, award, y=None):
        return None

    def award_only(self, award):
        """Nothing is learned, so no award of a rule step enters a transition."""

    @property
    def wants_rule_awards(self):
        return False

    def end_episode(self):
        if not self.inner.learns:
            self.inner.end_episode()

    @property
    def frozen(self):
        return True


__all__ = ['FrozenLearner', 'LearnerWrapper']
