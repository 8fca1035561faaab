"""The critic: ART-2 situation clusters, their award memory and values, semi-MDP transitions.

Each situation (:mod:`uhlm_ros.learners.situation`) falls into an ART-2 cluster (a new one, or
the nearest within radius r). A cluster keeps the awards seen in it (its award memory), the mean
return of each action executed there, and a value V learned from the returns of the decisions
taken in it: TD(0) on semi-MDP transitions (``returns='td'``) or Monte Carlo returns to the end
of the episode (``'episode'``). :mod:`uhlm_ros.learners.uhlm` gives the paper basis and the
departures.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners.base import (check_finite_award, check_one_of, check_unit_interval,
                                    N_OUTPUTS)
from uhlm_ros.learners.situation import same_vector
from uhlm_ros.models import ART2

RETURNS = ('td', 'episode')
VALUE_INITS = ('zero', 'first')
# 'episode' returns: open transitions kept at most (the oldest is completed as it stands)
MAX_OPEN = 1000


@dataclass(frozen=True)
class CriticConfig:
    """The situation clusters and their values (the critic part of ``uhlm`` and ``rnn_rl``)."""

    vigilance: float = spec(0.3, 'ART-2 radius R of a situation cluster (initial r when '
                            'adaptive).', min=0.0, max=10.0)
    adaptive_vigilance: bool = spec(False, 'Adapt r with the paper\'s rule (section III.B); '
                                    'false: a fixed radius.')
    max_clusters: int = spec(100, 'Cap on situation clusters (the nearest captures when full).',
                             min=1, max=100000)
    gamma: float = spec(0.9, 'Discount per control step (semi-MDP: gamma^k over k steps).',
                        min=0.0, max=0.999999)
    value_rate: float = spec(0.3, 'TD(0) learning rate of the cluster values V.', min=1e-6,
                             max=1.0)
    replay: bool = spec(True, 'On an award-free step the cluster\'s stored award stands in.')
    semi_mdp: bool = spec(True, 'Sum the rule steps\' awards into the transition (gamma^k '
                          'bootstrap); false: one-step TD between decisions.')
    returns: str = spec('td', 'What a decision is credited with: td (the semi-MDP TD(0) target '
                        'R + gamma^k V(c\') at the next decision) or episode (the discounted '
                        'return to the end of the episode, Monte Carlo: every later award, '
                        'no bootstrap).', choices=RETURNS)
    value_init: str = spec('zero', 'V of a new cluster: zero, or its first return (then the '
                           'actor is not credited on that first transition: no baseline yet).',
                           choices=VALUE_INITS)

    def __post_init__(self):
        for name in ('gamma', 'value_rate'):
            check_unit_interval(name, getattr(self, name))
        if not 0.0 <= float(self.vigilance):
            raise ValueError('vigilance must be >= 0')
        check_one_of('returns', self.returns, RETURNS)
        check_one_of('value_init', self.value_init, VALUE_INITS)
        if int(self.max_clusters) < 1:
            raise ValueError('max_clusters must be >= 1')


class Critic:
    """ART-2 over situation vectors of ``width``, the clusters' award memory and values, and
    the open transitions (:class:`~uhlm_ros.learners.semi_mdp.Transition`)."""

    def __init__(self, config, width):
        self.config = config
        n = int(config.max_clusters)
        self.art_ = ART2(width, vigilance=float(config.vigilance), max_clusters=n)
        self.values_ = np.zeros(n)
        self.award_sums_ = np.zeros(n)
        self.award_counts_ = np.zeros(n, dtype=np.int64)
        self.visits_ = np.zeros(n, dtype=np.int64)      # completed transitions
        # the mean return per cluster and executed action (baseline='other_side')
        self.side_sums_ = np.zeros((n, N_OUTPUTS))
        self.side_counts_ = np.zeros((n, N_OUTPUTS), dtype=np.int64)
        self.r_ = float(config.vigilance)
        self.last_created_sign_ = 0
        self._near = None           # (x, nearest cluster, distance) of the last predict
        self._pending = None        # returns='td': the transition the next decision completes
        self._open = []             # returns='episode': the episode's transitions, in order

    # -- clusters ------------------------------------------------------------------------------
    def value(self, s, x=None):
        """V of the cluster nearest to situation s (0 for none); remembered for ``x``."""
        c, d = self.art_._nearest(s)
        self._near = (x, c, d)            # the same x reaches learn() next: no second search
        return 0.0 if c < 0 else float(self.values_[c])

    def recognised(self):
        """The cluster of the last ``value`` when it lies within the radius, else -1."""
        _, c, d = self._near if self._near is not None else (None, -1, math.inf)
        return -1 if c < 0 or d > self.r_ else c

    def cluster(self, s, award, x=None):
        """ART-2 for situation s of a step with ``award``: (cluster, created). ``x`` (when the
        situation is x itself) reuses the last ``value``'s search of the same x."""
        art = self.art_
        near, self._near = self._near, None
        if near is not None and near[0] is not None and x is not None and \
                same_vector(near[0], x):
            c, d = near[1], near[2]
        else:
            c, d = art._nearest(s)
        sign = 1 if award > 0 else (-1 if award < 0 else 0)
        created = False
        if d > self.r_:
            if self.config.adaptive_vigilance and c >= 0 and (
                    sign == 0 or sign == self.last_created_sign_):
                self.r_ = d        # III.B: r = d, so the nearest cluster is recognised
            elif not art.full_:
                c = art._add(s)
                created = True
            # full: the nearest cluster captures
        if not created and c >= 0:
            art._update(c, s)
        self.last_created_sign_ = sign if created else 0
        return c, created

    def remember(self, c, award):
        """Cluster c's award memory takes ``award``; the award the step is credited with (on
        an award-free step with ``replay``, the cluster's mean award stands in)."""
        self.award_sums_[c] += award
        self.award_counts_[c] += 1
        if award == 0 and self.config.replay and self.award_counts_[c] > 1:
            award = float(self.award_sums_[c] / self.award_counts_[c])
        return award

    def side_means(self, c, actions):
        """(mean return, action) at cluster c for each of ``actions`` executed there."""
        return [(float(self.side_sums_[c, b] / self.side_counts_[c, b]), b)
                for b in actions if self.side_counts_[c, b] > 0]

    def best_mean(self, c, actions):
        """The best mean return at cluster c among ``actions`` (None: none was executed)."""
        means = self.side_means(c, actions)
        return max(m for m, _ in means) if means else None

    # -- values --------------------------------------------------------------------------------
    def return_of(self, t, next_value):
        """G = R + gamma^k V(c') of transition t (``next_value`` None: terminal, V = 0)."""
        boot = 0.0 if next_value is None else float(self.config.gamma) ** t.steps * next_value
        return t.ret + boot

    def learn_value(self, c, a, g):
        """Return g of action a at cluster c: its mean return and V(c) += beta delta. The TD
        error delta = g - V(c), or None for a cluster's first return under
        ``value_init='first'`` (V(c) = g: no baseline yet)."""
        self.side_sums_[c, a] += g
        self.side_counts_[c, a] += 1
        first = self.visits_[c] == 0
        self.visits_[c] += 1
        if first and self.config.value_init == 'first':
            self.values_[c] = g
            return None
        delta = g - self.values_[c]
        self.values_[c] += float(self.config.value_rate) * delta
        return delta

    # -- transitions ---------------------------------------------------------------------------
    def take_pending(self):
        """The transition the next decision completes (None: none), no longer open."""
        t, self._pending = self._pending, None
        return t

    def open(self, t):
        """Open transition t; the one to complete now as it stands (the oldest of too many
        'episode' returns), or None."""
        if self.config.returns == 'episode':
            self._open.append(t)
            if len(self._open) > MAX_OPEN:
                return self._open.pop(0)
            return None
        self._pending = t
        return None

    def add_to_open(self, award):
        """returns='episode': a later step's award enters every open transition's return."""
        for t in self._open:
            t.add(award, self.config.gamma)

    def award_only(self, award):
        """A rule step's award enters the open transitions (semi-MDP credit on)."""
        if self._pending is not None and self.config.semi_mdp:
            self._pending.add(check_finite_award(award), self.config.gamma)
        if self.config.semi_mdp:
            self.add_to_open(check_finite_award(award))

    def end_episode(self):
        """Every transition still open, in time order (completed as terminal by the caller)."""
        done = [] if self._pending is None else [self._pending]
        done += self._open
        self._pending = None
        self._open = []
        return done

    # -- persistence ---------------------------------------------------------------------------
    _ARRAYS = ('values', 'award_sums', 'award_counts', 'visits', 'side_sums', 'side_counts')
    # arrays a file written before they were kept may lack: they start at zero
    _OPTIONAL = ('visits', 'side_sums', 'side_counts')

    def get_state(self):
        state = {'art.' + k: v for k, v in self.art_._get_state().items()}
        state.update({name: getattr(self, name + '_') for name in self._ARRAYS})
        state['r'] = np.array(self.r_)
        return state

    def set_state(self, state):
        self.art_._set_state({k[4:]: v for k, v in state.items() if k.startswith('art.')})
        for name in self._ARRAYS:
            if name not in state and name in self._OPTIONAL:
                continue
            set_array(self, name, state[name])
        self.r_ = float(state['r'])
        self._near = None


def set_array(owner, name, value):
    """``owner.<name>_`` = a copy of saved array ``value``; ValueError for another shape."""
    arr = np.asarray(value)
    if arr.shape != getattr(owner, name + '_').shape:
        raise ValueError('%s has shape %s' % (name, arr.shape))
    setattr(owner, name + '_', arr.copy())
