"""Credit: what a completed decision teaches the actor, from its return and the critic's values.

The credit is the TD error delta = G - V(c) (``baseline='value'``) or the return against the
best mean return of the other side(s) executed in the same cluster (``'other_side'``). Its sign
chooses EBP (attraction, credit > 0) or EBPP (repulsion, credit < 0) of the executed action's
output unit; within ``credit_margin`` the actor is not credited. ``credit='sign'`` keeps the
actor's fixed rate, ``'scaled'`` multiplies it by min(|credit|, 1). The rule keeps no state, so
its config is the whole part. :mod:`uhlm_ros.learners.uhlm` gives the paper basis and the
departures.
"""
from dataclasses import dataclass

from sim_node.params import spec
from uhlm_ros.learners.base import check_finite, check_one_of

CREDITS = ('sign', 'scaled')
BASELINES = ('value', 'other_side')


@dataclass(frozen=True)
class CreditConfig:
    """The credit rule of ``uhlm`` and ``rnn_rl``."""

    credit: str = spec('sign', 'Actor step size: sign (fixed rate, the paper) or scaled by '
                       'min(|delta|, 1).', choices=CREDITS)
    credit_margin: float = spec(0.0, 'The actor is credited (EBP or EBPP by the sign of the TD '
                                'error) only when |delta| exceeds this (award units; 0: every '
                                'non-zero delta, the paper\'s sign rule).', min=0.0, max=1e6)
    baseline: str = spec('value', 'What the actor\'s credit compares a return with: value (the '
                         'cluster\'s V, the TD error) or other_side (the mean return of the '
                         'other side(s) tried at the same cluster; no credit before one was '
                         'tried).', choices=BASELINES)

    def __post_init__(self):
        check_one_of('credit', self.credit, CREDITS)
        check_one_of('baseline', self.baseline, BASELINES)
        check_finite('credit_margin', self.credit_margin, 0.0)

    @property
    def compares_sides(self):
        """True when the credit needs the other sides' mean return (``baseline='other_side'``)."""
        return self.baseline == 'other_side'

    def assign(self, g, delta, other):
        """(direction, scale) for return g with TD error ``delta`` and the other sides' best
        mean return ``other`` (None: none tried): direction +1 attracts, -1 repels, 0 leaves
        the actor alone; scale multiplies the actor's rate."""
        if self.compares_sides:
            # the executed side against the other side(s) tried here, not against V
            credit = 0.0 if other is None else g - other
        else:
            credit = delta
        scale = 1.0 if self.credit == 'sign' else min(abs(credit), 1.0)
        if abs(credit) <= float(self.credit_margin):
            return 0, scale        # within the margin: noise, the actor is not credited
        if credit > 0.0:
            return 1, scale
        if credit < 0.0:
            return -1, scale
        return 0, scale
