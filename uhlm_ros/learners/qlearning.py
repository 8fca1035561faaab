"""``qlearning``: classical tabular Q-learning on a discretised 15-vector (an anchor).

State: the nearest obstacle to the left (sectors 8, 9), ahead (5, 6, 7) and to the right
(3, 4), each in ``len(obstacle_bins) + 1`` bins of feature value (fraction of range_max); the
bearing to the target in ``bearing_bins`` sectors; the target distance in
``len(distance_bins) + 1`` bins. Reward: the critic's award as given (a real number).

Credit (the same semi-MDP rule as ``uhlm``): ``learn(x, award, y)`` opens a transition for the
judged step (its features, the executed action ``argmax y``, its award); awards of rule steps
that follow (``award_only``) are added discounted, ``R = sum_i gamma^i r_i`` over the k steps;
the next ``predict`` (the next decision) completes
``Q(s, a) += alpha (R + gamma^k max_a' Q(s', a') - Q(s, a))`` (with ``semi_mdp=False`` the rule
steps' awards are ignored and k = 1, the classic one-step rule); ``end_episode`` completes it
without the bootstrap term. ``predict`` returns a vector whose unique maximum is the chosen
action (greedy with seeded random tie-breaking, or random with probability ``exploration``).
"""
import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.base import (check_finite_award, epsilon_greedy_outputs, Learner,
                                    N_OUTPUTS, ParamDoc, StepInfo)
from uhlm_ros.learners.semi_mdp import OneTransition, Transition


@register('qlearning', 'classical tabular Q-learning on a discretised state (an anchor)')
class QLearner(OneTransition, Learner):
    """Tabular Q-learning, seeded epsilon-greedy."""

    PARAMS = {
        'alpha': ParamDoc('Q-learning rate alpha.', min=1e-6, max=1.0),
        'gamma': ParamDoc('Discount per control step.', min=0.0, max=0.999999),
        'exploration': ParamDoc('Probability of a random action while learning.',
                                min=0.0, max=1.0),
        'obstacle_bins': ParamDoc('Bin edges of the left/front/right obstacle features.'),
        'bearing_bins': ParamDoc('Number of target bearing sectors.', min=1),
        'distance_bins': ParamDoc('Bin edges of the target distance feature.'),
        'semi_mdp': ParamDoc('Sum the rule steps\' awards into the transition (gamma^k '
                             'bootstrap); false: one-step rule.'),
    }

    def __init__(self, alpha=0.2, gamma=0.9, exploration=0.1, obstacle_bins=(0.12, 0.3),
                 bearing_bins=8, distance_bins=(0.3,), semi_mdp=True, seed=None):
        self._store_params(locals())
        self._check_params()
        self.explore = True
        self._init_state()

    def _check_params(self):
        if not (0.0 < self.alpha <= 1.0 and 0.0 <= self.gamma < 1.0
                and 0.0 <= self.exploration <= 1.0):
            raise ValueError('need 0 < alpha <= 1, 0 <= gamma < 1, 0 <= exploration <= 1')
        if int(self.bearing_bins) < 1:
            raise ValueError('bearing_bins must be >= 1')

    def _init_state(self):
        self._obst = tuple(float(b) for b in self.obstacle_bins)
        self._dist = tuple(float(b) for b in self.distance_bins)
        n_obst = len(self._obst) + 1
        self.shape_ = (n_obst, n_obst, n_obst, int(self.bearing_bins), len(self._dist) + 1)
        self.q_ = np.zeros(self.shape_ + (N_OUTPUTS,))
        self.rng_ = np.random.default_rng(self.seed)
        self.updates_ = 0
        self._pending = None          # the open Transition (state: the discrete state)

    def state(self, x):
        """Discrete state (a tuple index into the Q table) of a 15-vector."""
        x = np.asarray(x, dtype=float)
        left = float(np.min(x[[8, 9]]))
        front = float(np.min(x[[5, 6, 7]]))
        right = float(np.min(x[[3, 4]]))
        bins = [int(np.searchsorted(self._obst, v, side='right')) for v in (left, front, right)]
        # feature 13 maps the bearing [-pi, pi) to [0, 1); bin b is centred on -pi + ...
        n = int(self.bearing_bins)
        shifted = (float(x[13]) + 0.5 / n) % 1.0
        bearing = min(int(shifted * n), n - 1)
        distance = int(np.searchsorted(self._dist, float(x[12]), side='right'))
        return tuple(bins) + (bearing, distance)

    def _discount(self):
        return self.gamma

    def _complete(self, next_state):
        t, self._pending = self._pending, None
        s, a, r, k = t.state, t.action, t.ret, t.steps
        target = r if next_state is None else \
            r + self.gamma ** k * float(np.max(self.q_[next_state]))
        # Q-learning (semi-MDP): Q(s, a) += alpha (R + gamma^k max Q(s') - Q(s, a))
        td = target - self.q_[s + (a,)]
        self.q_[s + (a,)] += self.alpha * td
        self.updates_ += 1
        return float(td)

    def predict(self, x):
        s = self.state(x)
        if self._pending is not None:
            self._complete(s)
        q = self.q_[s]
        return epsilon_greedy_outputs(q, self.exploration if self.explore else 0.0, self.rng_)

    def learn(self, x, award, y=None):
        award = check_finite_award(award)
        a = self._judged(y)
        self._pending = Transition(self.state(x), a, award)
        return StepInfo(branch='q', action=a)

    def _get_state(self):
        return {'q': self.q_, 'updates': np.array(self.updates_)}

    def _set_state(self, state):
        q = np.array(state['q'], dtype=float)
        if q.shape != self.q_.shape:
            raise ValueError('Q table of shape %s, expected %s' % (q.shape, self.q_.shape))
        self.q_ = q
        self.updates_ = int(state['updates'])
