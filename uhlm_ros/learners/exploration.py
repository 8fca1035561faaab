"""Exploration: which decisions the learner takes, and how its choice departs from the actor's.

Before the argmax of the actor's outputs: only the decision's own actions compete (a learner of
one ``decisions`` kind), the rule base's action gets ``rule_prior``, the award memory may choose
(``memory_choice``), a seeded random action fires with the decaying probability
``exploration * exploration_decay ** episode`` (at least ``exploration_min``), else a
count-based trial of an alternative (``try_alternatives``, where ``trial_when`` allows, at most
``trials_per_episode``). :mod:`uhlm_ros.learners.uhlm` gives the paper basis and the departures.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners.base import (check_finite, check_one_of, check_unit_interval,
                                    exploration_probability, N_OUTPUTS)

DECISIONS = ('all', 'hit', 'band')
TRIAL_WHEN = ('always', 'bad')
# The alternatives a count-based trial may take per decision (the agent refuses BACK in the band
# and reads KEEP/BACK at a hit as the rule's own side).
ALTERNATIVES = {'hit': (1, 2), 'band': (0, 1, 2)}


@dataclass(frozen=True)
class ExplorationConfig:
    """The exploration part of ``uhlm`` and ``rnn_rl``."""

    exploration: float = spec(0.2, 'Initial exploration probability (random action) while '
                              'learning.', min=0.0, max=1.0)
    exploration_decay: float = spec(0.85, 'Exploration factor per episode.', min=0.0, max=1.0)
    exploration_min: float = spec(0.0, 'Floor of the exploration probability.', min=0.0,
                                  max=1.0)
    decisions: str = spec('all', 'Which model-zone decisions the learner takes (the boundary '
                          'rule base): all, only the side at a hit point, or only early '
                          'steering in the band; the others stay the rule base\'s.',
                          choices=DECISIONS)
    rule_prior: float = spec(0.0, 'Margin added to the output of the rule base\'s own action '
                             'before the argmax: the learner follows the rule until its actor '
                             'prefers another action by more (0: off).', min=0.0, max=10.0)
    try_alternatives: int = spec(0, 'Count-based exploration: at a recognised situation cluster '
                                 'where the rule\'s action was taken this many times (and no '
                                 'random exploration fired), take an alternative tried fewer '
                                 'times, once each (0: off).', min=0, max=100)
    trial_when: str = spec('always', 'Where a count-based trial may happen: always (at every '
                           'recognised cluster) or bad (only at a cluster whose value V is '
                           'below bad_value: a situation whose outcomes were bad).',
                           choices=TRIAL_WHEN)
    bad_value: float = spec(0.0, 'trial_when=bad: a cluster with V below this (award units) '
                            'counts as bad (the maze critic: below 0 = its returns mostly '
                            'missed the goal).', min=-1e6, max=1e6)
    trials_per_episode: int = spec(0, 'At most this many count-based trials per episode, so an '
                                   'episode\'s outcome can be told apart by the one choice '
                                   'that changed (0: no limit).', min=0, max=1000)
    memory_choice: bool = spec(False, 'At a recognised cluster where two or more of the '
                               'decision\'s actions were tried, take the one of the best mean '
                               'return when it leads the next by more than credit_margin '
                               '(false: the actor always).')

    def __post_init__(self):
        for name in ('exploration', 'exploration_decay', 'exploration_min'):
            check_unit_interval(name, getattr(self, name))
        check_one_of('decisions', self.decisions, DECISIONS)
        if not (math.isfinite(float(self.rule_prior)) and float(self.rule_prior) >= 0.0):
            raise ValueError('rule_prior must be finite and >= 0')
        if int(self.try_alternatives) < 0:
            raise ValueError('try_alternatives must be >= 0')
        if int(self.trials_per_episode) < 0:
            raise ValueError('trials_per_episode must be >= 0')
        check_one_of('trial_when', self.trial_when, TRIAL_WHEN)
        check_finite('bad_value', self.bad_value)

    def probability(self, episodes):
        """The random exploration probability after ``episodes`` episodes."""
        return exploration_probability(self.exploration, self.exploration_decay,
                                       self.exploration_min, episodes)


def alternatives(kind):
    """The actions a decision of ``kind`` chooses among (every action for another kind)."""
    return ALTERNATIVES.get(kind, range(N_OUTPUTS))


class Explorer:
    """The decision the agent notes, and the choice made of the actor's outputs for it; counts
    the actions executed per situation cluster (``tries_``) for the count-based trials."""

    def __init__(self, config, n_clusters, rng):
        self.config = config
        self.rng = rng                 # the learner's Generator (shared, not owned)
        self.tries_ = np.zeros((int(n_clusters), N_OUTPUTS), dtype=np.int64)
        self._decision = None       # (kind, rule's action) from the agent's note_decision
        self._trialled = None       # (cluster, action) of the count-based trial just asked
        self._trials_now = 0        # count-based trials in this episode
        self.last_kind = None       # the decision kind of the last predict

    def note_decision(self, kind, default):
        """The agent's hint before ``predict``: which decision (``'hit'``, ``'band'``) and the
        rule base's own action for it."""
        self._decision = (str(kind), int(default))

    def take_decision(self):
        """(kind, rule's action) of this decision ((None, None): not noted), forgotten once
        taken; None when the decision is not one this learner takes."""
        kind, default = self._decision or (None, None)
        self._decision = None
        self._trialled = None
        if kind is not None and self.config.decisions != 'all' and kind != self.config.decisions:
            return None      # not this learner's decision: a rule step (its award is summed)
        self.last_kind = kind
        return kind, default

    def choose(self, y, kind, default, critic, margin, probability):
        """The outputs for the actor's ``y`` at a decision of ``kind`` whose rule action is
        ``default``; ``critic`` knows the recognised cluster, ``margin`` is the credit margin
        and ``probability`` the random exploration's (None: not exploring)."""
        cfg = self.config
        out = np.array(y, dtype=float)
        if kind in ALTERNATIVES and cfg.decisions != 'all':
            # a learner of one decision: only the actions the agent carries out as it compete
            # (at a hit the two sides; KEEP or BACK would hand the choice back unlearned)
            low = float(out.min()) - 1.0
            for a in range(N_OUTPUTS):
                if a not in ALTERNATIVES[kind]:
                    out[a] = low
        if default is not None and 0 <= default < N_OUTPUTS:
            out[default] += float(cfg.rule_prior)
        if cfg.memory_choice and kind in ALTERNATIVES:
            _lift(out, self._memory_choice(kind, critic, margin))
        if probability is not None and self.rng.random() < probability:
            _lift(out, int(self.rng.integers(N_OUTPUTS)))     # the explored action
        elif probability is not None and int(cfg.try_alternatives) > 0 and default is not None:
            _lift(out, self._trial(kind, default, critic))
        return out

    def _memory_choice(self, kind, critic, margin):
        """memory_choice: the action of the best mean return at the recognised cluster, when it
        leads the next tried one by more than ``margin``; else None."""
        c = critic.recognised()
        if c < 0:
            return None
        means = critic.side_means(c, ALTERNATIVES[kind])
        if len(means) < 2:
            return None
        means.sort(reverse=True)
        if means[0][0] - means[1][0] > float(margin):
            return means[0][1]
        return None

    def _trial(self, kind, default, critic):
        """Count-based exploration at a recognised cluster: an alternative tried fewer times
        than the rule's action once the rule's action was taken ``try_alternatives`` times."""
        cfg = self.config
        c = critic.recognised()
        if c < 0:
            return None                   # a new situation: the rule (or the actor) first
        tries = self.tries_[c]
        if tries[default] < int(cfg.try_alternatives):
            return None
        options = [a for a in ALTERNATIVES.get(kind, (0, 1, 2)) if a != default and
                   tries[a] < 1]
        if not options:
            return None
        if cfg.trial_when == 'bad' and critic.values_[c] >= float(cfg.bad_value):
            return None          # the rule's outcomes here were good enough: nothing to try
        if 0 < int(cfg.trials_per_episode) <= self._trials_now:
            return None          # one change per episode: its outcome is the trial's
        self._trials_now += 1
        a = options[0]
        tries[a] += 1          # counted when asked: a choice the agent refuses is not retried
        self._trialled = (c, a)
        return a

    def count(self, c, a):
        """Action a was executed at cluster c (a trial was counted when it was asked)."""
        if self._trialled != (c, a):
            self.tries_[c, a] += 1

    def end_episode(self):
        self._trials_now = 0


def _lift(out, a):
    """Make action a (None: none) the argmax of ``out``."""
    if a is not None:
        out[a] = float(out.max()) + 1e-3
