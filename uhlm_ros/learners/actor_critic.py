"""The actor-critic learners' frame: an actor composed with the shared parts.

An :class:`ActorCritic` is an actor (``ACTOR``, trained by EBP and EBPP on its executed output
unit: :class:`EBPActor`) and four parts shared by every actor-critic learner, each with one job
and its own config:

=================  ==============================  ===========================================
argument           config                          job
=================  ==============================  ===========================================
``actor``          the learner's actor config      chooses the action (argmax of its outputs)
                   (an :class:`EBPActorConfig`)
``encoding``       :class:`SituationConfig`        what a situation is (the vector ART-2 sees)
``critic``         :class:`CriticConfig`           situation clusters, award memory, values,
                                                   semi-MDP transitions
``credit_rule``    :class:`CreditConfig`           what a completed decision teaches the actor
                                                   (stateless: the config is the part)
``explorer``       :class:`ExplorationConfig`      which decisions are taken, and exploration
=================  ==============================  ===========================================

Their fields are the learner's flat parameters (``PARTS``, :mod:`uhlm_ros.learners.base`).
:mod:`uhlm_ros.learners.uhlm` describes the model, its paper basis and its departures.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners.base import (check_finite_award, check_one_of, Learner, N_INPUTS,
                                    StepInfo)
from uhlm_ros.learners.credit import CreditConfig
from uhlm_ros.learners.critic import Critic, CriticConfig, set_array
from uhlm_ros.learners.exploration import alternatives, ExplorationConfig, Explorer
from uhlm_ros.learners.semi_mdp import Transition
from uhlm_ros.learners.situation import SituationConfig, SituationEncoder
from uhlm_ros.models.common import check_positive_int, check_real, check_vector
from uhlm_ros.models.mlp import _gaussian_phi, ebpp_phi, EBPP_VARIANTS


@dataclass(frozen=True)
class EBPActorConfig:
    """The fields every EBP/EBPP actor has, with the defaults of ``rnn_rl``'s Elman actor; an
    actor's config extends it and gives its own defaults with :func:`ebp_spec`."""

    rate: float = spec(0.5, 'EBP/EBPP learning rate r of the actor.', min=0.0, max=100.0)
    iterations: int = spec(1, 'EBP/EBPP iterations per credited step (the paper: 1 or 5).',
                           min=1, max=100)
    ebpp: str = spec('gaussian-signed', 'EBPP phi variant (see the models README).',
                     choices=EBPP_VARIANTS)
    k: float = spec(1.0, 'EBPP timidity k.', min=1e-9, max=100.0)
    sigma: float = spec(0.2, 'EBPP sensitivity sigma (Gaussian variants).', min=1e-9,
                        max=100.0)
    target: float = spec(0.9, 'EBP target of the executed unit on a positive TD error.',
                         min=0.5, max=1.0)
    jitter: float = spec(0.5, 'Size of the seeded jitter added to the initial weights 1/n.',
                         min=0.0, max=10.0)

    def __post_init__(self):
        check_real('rate', self.rate, minimum=0.0)
        check_positive_int('iterations', self.iterations)
        check_one_of('ebpp', self.ebpp, EBPP_VARIANTS)
        check_real('k', self.k, minimum=0.0, strict=True)
        check_real('sigma', self.sigma, minimum=0.0, strict=True)
        check_real('target', self.target)
        check_real('jitter', self.jitter, minimum=0.0)


def ebp_spec(name, default):
    """Field ``name`` of :class:`EBPActorConfig` with another ``default`` (its description and
    range kept)."""
    meta = dict(EBPActorConfig.__dataclass_fields__[name].metadata['param'])
    return spec(default, meta.pop('description'), **meta)


def repel_phi(y, variant, k, sigma):
    """EBPP phi of one output at its own value (d = y): every variant gives k y (1 - y) or k."""
    ya = np.array([y])
    if variant in ('gaussian', 'gaussian-signed'):
        return float(_gaussian_phi(ya, ya.copy(), k, sigma, variant == 'gaussian-signed')[0])
    return float(ebpp_phi(ya, ya.copy(), variant, k, sigma)[0])


class EBPActor:
    """An actor credited on its executed output unit only: EBP toward ``target`` (attract) or
    EBPP with the danger vector d = y (repel), ``iterations`` times. A subclass gives
    ``_train(x, a, phi_of, scale, memo)`` (one step with phi_a = phi_of(y_a), the other units'
    phi zero, at the rate times ``scale``) and what :class:`ActorCritic` asks of an actor:
    ``act(x, commit)`` -> (outputs, memo), ``memo(x)``, ``hidden_of(x, memo)``,
    ``hidden_width()``, ``get_state()`` / ``set_state(state)``."""

    def __init__(self, config):
        self.config = config

    def attract(self, x, a, scale, memo):
        target = float(self.config.target)
        for _ in range(int(self.config.iterations)):
            # III.B EBP on the executed unit only: phi_a = y_a (1 - y_a) (d_a - y_a)
            self._train(x, a, lambda ya: ya * (1.0 - ya) * (target - ya), scale, memo)

    def repel(self, x, a, scale, memo):
        cfg = self.config
        for _ in range(int(cfg.iterations)):
            # III.B EBPP (a = -1) away from the danger vector d = y, on the executed unit only
            self._train(x, a, lambda ya: repel_phi(ya, cfg.ebpp, cfg.k, cfg.sigma), -scale,
                        memo)

    def end_episode(self):
        """The episode ended (a recurrent actor forgets its context)."""


def learned_attribute(part, name):
    """Learned attribute ``name`` of part ``part``, read and written as the learner's own."""
    return property(lambda self: getattr(getattr(self, part), name),
                    lambda self, value: setattr(getattr(self, part), name, value),
                    doc='``%s.%s``' % (part, name))


class ActorCritic(Learner):
    """An actor (``ACTOR``, built from the ``actor`` config and the seeded Generator) and the
    parts of the module table. A subclass names its actor class and config (``ACTOR``,
    ``PARTS['actor']``) and gives the constructor, whose defaults are its parameters' defaults.
    """

    ACTOR = None
    PARTS = {'encoding': SituationConfig, 'critic': CriticConfig, 'credit_rule': CreditConfig,
             'explorer': ExplorationConfig}
    # the map memory's switch and sizes are the controller's (navigation.map_memory); a file
    # that holds them among this learner's parameters still loads
    _MOVED_PARAMS = ('map_memory', 'memory_radius', 'memory_max')

    # the parts' learned state, on the learner as scikit-learn keeps it
    art_ = learned_attribute('critic_', 'art_')
    values_ = learned_attribute('critic_', 'values_')
    award_sums_ = learned_attribute('critic_', 'award_sums_')
    award_counts_ = learned_attribute('critic_', 'award_counts_')
    visits_ = learned_attribute('critic_', 'visits_')
    side_sums_ = learned_attribute('critic_', 'side_sums_')
    side_counts_ = learned_attribute('critic_', 'side_counts_')
    r_ = learned_attribute('critic_', 'r_')
    tries_ = learned_attribute('explorer_', 'tries_')

    def _check_params(self):
        for part, config in self.PARTS.items():
            if not isinstance(getattr(self, part), config):
                raise TypeError('%s must be a %s, got %r'
                                % (part, config.__name__, getattr(self, part)))

    def set_params(self, **params):
        super().set_params(**params)
        for part in ('actor', 'encoding', 'critic', 'explorer'):   # read their new configs
            getattr(self, part + '_').config = getattr(self, part)
        return self

    # -- fitted state --------------------------------------------------------------------------
    def _init_state(self):
        self.rng_ = np.random.default_rng(self.seed)
        self.actor_ = self.ACTOR(self.actor, self.rng_)
        self.encoding_ = SituationEncoder(self.encoding)
        self.critic_ = Critic(self.critic,
                              self.encoding_.width() or self.actor_.hidden_width())
        self.explorer_ = Explorer(self.explorer, self.critic.max_clusters, self.rng_)
        self.episodes_ = 0
        self.explore = True

    @property
    def n_clusters(self):
        return self.critic_.art_.n_clusters_

    @property
    def vigilance_(self):
        return self.critic_.r_

    def exploration_now(self):
        """The exploration probability of the current episode."""
        return self.explorer_.config.probability(self.episodes_)

    # -- a decision ----------------------------------------------------------------------------
    def note_decision(self, kind, default):
        """The agent's hint before ``predict``: which decision (``'hit'``, ``'band'``) and the
        rule base's own action for it."""
        self.explorer_.note_decision(kind, default)

    def note_place(self, pose, goal):
        """The agent's pose (x, y, yaw) and goal (x, y) of the decision ``predict`` comes next
        (situation='place'; a learner of another situation ignores it)."""
        self.encoding_.note_place(pose, goal)

    def predict(self, x):
        x = check_vector('x', x, N_INPUTS)
        decision = self.explorer_.take_decision()
        place = self.encoding_.take_place()
        if decision is None:
            return None      # not this learner's decision: a rule step (its award is summed)
        kind, default = decision
        y, memo = self.actor_.act(x)
        value = self.critic_.value(self.encoding_.encode(x, memo, self.actor_, place), x)
        pending = self.critic_.take_pending()
        if pending is not None:
            self._complete(pending, value)
        return self.explorer_.choose(y, kind, default, self.critic_,
                                     self.credit_rule.credit_margin,
                                     self.exploration_now() if self.explore else None)

    def learn(self, x, award, y=None):
        award = check_finite_award(award)
        x = check_vector('x', x, N_INPUTS)
        critic = self.critic_
        pending = critic.take_pending()
        if pending is not None:          # two judged steps with no decision between
            self._complete(pending, None)
        critic.add_to_open(award)
        memo = self.actor_.memo(x)
        if y is None:
            y = self.actor_.act(x, commit=False)[0]
        a = int(np.argmax(y))
        c, created = critic.cluster(self.encoding_.encode(x, memo, self.actor_), award,
                                    x if self.encoding_.reuses_nearest else None)
        if c >= 0:
            self.explorer_.count(c, a)
            award = critic.remember(c, award)
        overflow = critic.open(Transition(x, a, award, c, memo, self.explorer_.last_kind))
        if overflow is not None:
            self._complete(overflow, None)
        return StepInfo(branch='created' if created else 'recognized', created=created,
                        cluster=c, cluster_award=int(np.sign(award)), action=a,
                        vigilance=critic.r_,
                        value=float(critic.values_[c]) if c >= 0 else math.nan)

    def award_only(self, award):
        self.critic_.award_only(award)

    def end_episode(self):
        for t in self.critic_.end_episode():        # Monte Carlo returns, in time order
            self._complete(t, None)
        self.explorer_.end_episode()
        self.episodes_ += 1
        self.actor_.end_episode()

    def _complete(self, t, next_value):
        """delta = R + gamma^k V(c') - V(c); V(c) += beta delta; credit the executed unit."""
        c, a = t.cluster, t.action
        if c < 0:
            return
        critic = self.critic_
        g = critic.return_of(t, next_value)
        other = (critic.best_mean(c, [b for b in alternatives(t.kind) if b != a])
                 if self.credit_rule.compares_sides else None)
        delta = critic.learn_value(c, a, g)
        if delta is None:
            # no baseline yet: V(c) starts at the first return, the actor is not credited
            self.last_td_ = 0.0
            return
        direction, scale = self.credit_rule.assign(g, delta, other)
        if direction > 0:
            self.actor_.attract(t.state, a, scale, t.memo)
        elif direction < 0:
            self.actor_.repel(t.state, a, scale, t.memo)
        self.last_td_ = float(delta)

    # -- persistence ---------------------------------------------------------------------------
    def _get_state(self):
        state = self.critic_.get_state()
        state.update(tries=self.explorer_.tries_, episodes=np.array(self.episodes_))
        state.update({'actor.' + k: v for k, v in self.actor_.get_state().items()})
        return state

    def _set_state(self, state):
        self.critic_.set_state(state)
        if 'tries' in state:           # a file from before these counts: they start at zero
            set_array(self.explorer_, 'tries', state['tries'])
        self.episodes_ = int(state['episodes'])
        self.encoding_.forget()
        self.actor_.set_state({k[6:]: v for k, v in state.items() if k.startswith('actor.')})
