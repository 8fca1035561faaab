"""``td_falcon``: TD-FALCON (Tan, Lu & Xiao, IEEE TNN 19(2), 2008), an anchor.

Fusion ART with three input fields: state S (the 15-vector clipped to [0, 1], complement coded,
30 values), action A (one-hot, 4 values) and reward R = (Q, 1 - Q). Each code j has a template
per field (uncommitted: all ones).

* Choice: T_j = sum_k gamma_k |x^k ^ w_j^k| / (alpha + |w_j^k|) (^ = fuzzy AND, elementwise
  min; |.| = L1 norm), contributions ``gamma_k`` = (``gamma_state``, ``gamma_action``, 0).
* Resonance: the match m_j^k = |x^k ^ w_j^k| / |x^k| >= rho_k in every field with vigilance
  (state ``rho_state``, action 1 (the exact action), reward ``rho_reward`` when learning).
* Direct code access (action selection): for each action a, S = state and A = one-hot(a) pick
  the resonating code with the highest choice; its reward template gives Q(s, a) = w^R_0 (no
  resonating code: ``q_init``). epsilon-greedy on Q with a per-episode decaying exploration.
* TD(Q) with the bounded Q rule, on semi-MDP transitions (as ``uhlm``): the awards of the k
  steps of a transition are summed discounted and mapped to [0, 1] by
  r = (clip(R / ``reward_scale``, -1, 1) + 1) / 2 (``reward_scale`` 1: the paper's rewards in
  [-1, 1] as they are; the maze critic's returns of about +-240 need their own scale);
  TDerr = r + discount^k max_a' Q(s', a') - Q(s, a);
  Q <- Q + ``td_rate`` TDerr (1 - Q) (stays in [0, 1]); then (S, A, (Q, 1 - Q)) is learned by
  the resonating code (or a new one): fast learning ``beta`` = 1 on S and A
  (w <- (1 - beta) w + beta (x ^ w)); the reward template is overwritten,
  w^R <- (1 - beta) w^R + beta x^R (a fuzzy AND could only lower Q; this is our reading).
* ``max_codes`` caps the codes; when full, the best-choice code learns (a simplification).

Parameters: the paper is not available offline here; the defaults follow what the lead recalls
of its published values (unverified): alpha = 0.1, beta = 1.0, gamma = (0.5, 0.5, 0), reward
vigilance 0.5, TD rate 0.5, discount 0.1, Q bounded in [0, 1], epsilon decaying from 0.5. The
state vigilance is not recalled; it is tuned like every anchor (docs/results.md).
"""
import math

import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.base import (check_finite_award, check_unit_interval,
                                    epsilon_greedy_outputs, exploration_probability, Learner,
                                    N_INPUTS, N_OUTPUTS, ParamDoc, StepInfo)
from uhlm_ros.learners.semi_mdp import OneTransition, Transition
from uhlm_ros.models.common import check_vector


@register('td_falcon', 'TD-FALCON (Tan, Lu & Xiao 2008): fusion ART with TD(Q) values '
          '(an anchor)')
class TDFALCON(OneTransition, Learner):
    """Fusion ART over state, action and reward fields with bounded TD(Q) values."""

    PARAMS = {
        'alpha': ParamDoc('Choice parameter alpha (every field).', min=1e-9, max=10.0),
        'beta': ParamDoc('Learning rate beta of the templates (1: fast learning).', min=0.0,
                         max=1.0),
        'gamma_state': ParamDoc('Contribution of the state field to the choice.', min=0.0,
                                max=1.0),
        'gamma_action': ParamDoc('Contribution of the action field to the choice.', min=0.0,
                                 max=1.0),
        'rho_state': ParamDoc('Vigilance of the state field.', min=0.0, max=1.0),
        'rho_reward': ParamDoc('Vigilance of the reward field while learning.', min=0.0,
                               max=1.0),
        'td_rate': ParamDoc('TD learning rate of the bounded Q rule.', min=0.0, max=1.0),
        'discount': ParamDoc('Discount per control step (semi-MDP: discount^k).', min=0.0,
                             max=0.999999),
        'q_init': ParamDoc('Q of a state-action pair no code resonates with.', min=0.0,
                           max=1.0),
        'exploration': ParamDoc('Initial probability of a random action while learning.',
                                min=0.0, max=1.0),
        'exploration_decay': ParamDoc('Exploration factor per episode.', min=0.0, max=1.0),
        'exploration_min': ParamDoc('Floor of the exploration probability.', min=0.0,
                                    max=1.0),
        'max_codes': ParamDoc('Cap on the number of codes.', min=1, max=100000),
        'reward_scale': ParamDoc('Awards are divided by this before the bounded Q rule maps '
                                 'them from [-1, 1] to [0, 1] (1: as they are).', min=1e-6,
                                 max=1e6),
        'semi_mdp': ParamDoc('Sum the rule steps\' awards into the transition; false: '
                             'one-step TD between decisions.'),
    }

    def __init__(self, alpha=0.1, beta=1.0, gamma_state=0.5, gamma_action=0.5,
                 rho_state=0.9, rho_reward=0.5, td_rate=0.5, discount=0.1, q_init=0.5,
                 exploration=0.5, exploration_decay=0.8, exploration_min=0.0,
                 max_codes=2000, semi_mdp=True, reward_scale=1.0, seed=None):
        self._store_params(locals())
        self._check_params()
        self._init_state()

    def _check_params(self):
        for name in ('beta', 'gamma_state', 'gamma_action', 'rho_state', 'rho_reward',
                     'td_rate', 'discount', 'q_init', 'exploration', 'exploration_decay',
                     'exploration_min'):
            check_unit_interval(name, getattr(self, name))
        if not float(self.alpha) > 0.0:
            raise ValueError('alpha must be > 0')
        if int(self.max_codes) < 1:
            raise ValueError('max_codes must be >= 1')
        if not (math.isfinite(float(self.reward_scale)) and float(self.reward_scale) > 0.0):
            raise ValueError('reward_scale must be finite and > 0, got %r'
                             % (self.reward_scale,))

    def _init_state(self):
        cap = int(self.max_codes)
        self.rng_ = np.random.default_rng(self.seed)
        self.w_state_ = np.ones((cap, 2 * N_INPUTS))
        self.w_action_ = np.ones((cap, N_OUTPUTS))
        self.w_reward_ = np.ones((cap, 2))
        self.n_codes_ = 0
        self.episodes_ = 0
        self.explore = True
        self._pending = None          # the open Transition (state: the coded state vector)

    @property
    def n_clusters(self):
        return self.n_codes_

    def exploration_now(self):
        return exploration_probability(self.exploration, self.exploration_decay,
                                       self.exploration_min, self.episodes_)

    # -- fusion ART ----------------------------------------------------------------------------
    @staticmethod
    def _code(x):
        s = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        return np.concatenate([s, 1.0 - s])       # complement coding

    def _state_terms(self, s):
        """|s ^ w^S_j| and |w^S_j| of the committed codes."""
        n = self.n_codes_
        w = self.w_state_[:n]
        return np.minimum(w, s).sum(axis=1), w.sum(axis=1)

    def _q_values(self, s):
        """Q(s, a) for every action by direct code access, and the code of each (-1: none)."""
        n = self.n_codes_
        q = np.full(N_OUTPUTS, float(self.q_init))
        codes = np.full(N_OUTPUTS, -1)
        if n == 0:
            return q, codes
        inter, norm = self._state_terms(s)
        match_s = inter / float(N_INPUTS)            # |s| = 15 under complement coding
        choice_s = float(self.gamma_state) * inter / (float(self.alpha) + norm)
        wa = self.w_action_[:n]
        wa_norm = wa.sum(axis=1)
        for a in range(N_OUTPUTS):
            # |onehot(a) ^ w^A_j| = w^A_j[a]; the action field's vigilance is 1
            ok = (match_s >= float(self.rho_state)) & (wa[:, a] >= 1.0)
            if not ok.any():
                continue
            t = choice_s + float(self.gamma_action) * wa[:, a] / (float(self.alpha) + wa_norm)
            t[~ok] = -np.inf
            j = int(np.argmax(t))
            codes[a] = j
            q[a] = self.w_reward_[j, 0]
        return q, codes

    def _learn_code(self, s, a, q):
        """Resonance search for (s, onehot(a), (q, 1 - q)); fast learning of the winner."""
        n = self.n_codes_
        xr = np.array([q, 1.0 - q])
        j = -1
        if n:
            inter, norm = self._state_terms(s)
            wa = self.w_action_[:n]
            wr = self.w_reward_[:n]
            match_r = np.minimum(wr, xr).sum(axis=1)      # |x^R| = 1
            ok = (inter / float(N_INPUTS) >= float(self.rho_state)) & (wa[:, a] >= 1.0) & \
                (match_r >= float(self.rho_reward))
            t = float(self.gamma_state) * inter / (float(self.alpha) + norm) + \
                float(self.gamma_action) * wa[:, a] / (float(self.alpha) + wa.sum(axis=1))
            if ok.any():
                t[~ok] = -np.inf
                j = int(np.argmax(t))
            elif n >= int(self.max_codes):
                j = int(np.argmax(t))                      # full: the best choice learns
        created = j < 0
        if created:
            j = n
            self.n_codes_ += 1
        beta = float(self.beta)
        xa = np.zeros(N_OUTPUTS)
        xa[a] = 1.0
        # template learning: w <- (1 - beta) w + beta (x ^ w)
        self.w_state_[j] = (1.0 - beta) * self.w_state_[j] + beta * np.minimum(s,
                                                                               self.w_state_[j])
        self.w_action_[j] = (1.0 - beta) * self.w_action_[j] + beta * np.minimum(
            xa, self.w_action_[j])
        if created:
            self.w_action_[j] = xa
        self.w_reward_[j] = (1.0 - beta) * self.w_reward_[j] + beta * xr
        return j, created

    # -- operation -----------------------------------------------------------------------------
    def predict(self, x):
        x = check_vector('x', x, N_INPUTS)
        s = self._code(x)
        q, _ = self._q_values(s)
        if self._pending is not None:
            self._complete(float(q.max()))
        return epsilon_greedy_outputs(q, self.exploration_now() if self.explore else 0.0,
                                      self.rng_)

    def learn(self, x, award, y=None):
        award = check_finite_award(award)
        x = check_vector('x', x, N_INPUTS)
        a = self._judged(y)
        self._pending = Transition(self._code(x), a, award)
        return StepInfo(branch='q', action=a)

    def end_episode(self):
        super().end_episode()
        self.episodes_ += 1

    def _discount(self):
        return self.discount

    def _complete(self, next_max):
        t, self._pending = self._pending, None
        s, a, ret, k = t.state, t.action, t.ret, t.steps
        r = (min(max(ret / float(self.reward_scale), -1.0), 1.0) + 1.0) / 2.0
        q, _ = self._q_values(s)
        boot = 0.0 if next_max is None else float(self.discount) ** k * next_max
        td = r + boot - q[a]
        # bounded Q rule: Q <- Q + alpha TDerr (1 - Q)
        q_new = min(max(q[a] + float(self.td_rate) * td * (1.0 - q[a]), 0.0), 1.0)
        self._learn_code(s, a, q_new)
        return float(td)

    def _get_state(self):
        n = self.n_codes_
        return {'w_state': self.w_state_[:n], 'w_action': self.w_action_[:n],
                'w_reward': self.w_reward_[:n], 'episodes': np.array(self.episodes_)}

    def _set_state(self, state):
        ws = np.asarray(state['w_state'], dtype=float)
        wa = np.asarray(state['w_action'], dtype=float)
        wr = np.asarray(state['w_reward'], dtype=float)
        n = ws.shape[0]
        if ws.shape != (n, 2 * N_INPUTS) or wa.shape != (n, N_OUTPUTS) or wr.shape != (n, 2) \
                or n > int(self.max_codes):
            raise ValueError('code templates of inconsistent shapes')
        self.w_state_[:n], self.w_action_[:n], self.w_reward_[:n] = ws, wa, wr
        self.n_codes_ = n
        self.episodes_ = int(state['episodes'])
        if not math.isfinite(float(np.sum(ws))):
            raise ValueError('templates are not finite')
