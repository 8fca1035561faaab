"""The learner choices behind one interface: what acts (and learns) in the model zone.

=============  ===========================================================================
name           what it is
=============  ===========================================================================
mlp_art_rl     MLP-ART-RL (section III.B pseudo-code), the paper's model; the default
mlp_rl         MLP-RL: MLP with EBP/EBPP and the memory of the last awarded output, no ART
mlp            the paper's comparison: an MLP without ART, memory and punishment (EBP toward
               the awarded output on +1, nothing otherwise)
rules          no learning: the goal-seeking rule acts in the model zone too
random         no learning: a seeded uniformly random action in the model zone (a floor)
qlearning      classical tabular Q-learning on a discretised state (the contrast the paper
               draws), seeded epsilon-greedy; not one of the paper's models
mlp_art_rl_current_award
               improved variant (not the paper's): MLP-ART-RL whose recognised cluster is
               trained by EBP/EBPP according to the CURRENT award (the stored one only when
               the current award is 0), and whose stored award follows the current one
mlp_target_action
               improved variant (not the paper's): a plain MLP (no ART, memory or
               punishment) trained by EBP toward the one-hot vector of the action taken on
               +1 (the literal ``mlp`` target, the produced output itself, teaches nothing)
=============  ===========================================================================

Every learner has ``predict(x)`` (4 outputs or None), ``learn(x, award, y)``, ``learns``,
``n_clusters``, ``vigilance`` and ``save(path)``; ``load_learner(path)`` restores one.
"""
import functools
import inspect
import json
import math
import os
import tempfile
import zipfile

import numpy as np

from uhlm_ros.navigation.actions import N_ACTIONS
from uhlm_ros.navigation.features import N_FEATURES

LEARNERS = ('mlp_art_rl', 'mlp_rl', 'mlp', 'rules', 'random', 'qlearning',
            'mlp_art_rl_current_award', 'mlp_target_action', 'bug2')
MODEL_LEARNERS = ('mlp_art_rl', 'mlp_rl', 'mlp', 'mlp_art_rl_current_award',
                  'mlp_target_action')


class ModelLearner:
    """Adapter over a model of :mod:`uhlm_ros.models` with ``predict``/``learn``/``save``."""

    learns = True

    def __init__(self, name, model):
        self.name = name
        self.model = model

    def predict(self, x):
        return self.model.predict(x)

    def learn(self, x, award, y=None):
        # The paper's models take a in {-1, 0, +1}: a real-valued total award (critic
        # components) reaches them as its sign.
        return self.model.learn(x, int(np.sign(award)), y=y)

    @property
    def n_clusters(self):
        return int(getattr(self.model, 'n_clusters_', 0))

    @property
    def vigilance(self):
        return float(getattr(self.model, 'vigilance_', math.nan))

    def save(self, path):
        self.model.save(path)


class RulesLearner:
    """No model: the hybrid policy's goal-seeking rule also acts in the model zone."""

    name = 'rules'
    learns = False
    n_clusters = 0
    vigilance = math.nan

    def predict(self, x):
        return None

    def learn(self, x, award, y=None):
        return None

    def save(self, path):
        """Nothing is learned, so nothing is saved."""


class RandomLearner(RulesLearner):
    """A uniformly random action in the model zone, from a seeded Generator (a floor)."""

    name = 'random'

    def __init__(self, seed=None):
        self.rng = np.random.default_rng(seed)

    def predict(self, x):
        return self.rng.random(N_ACTIONS)


class QLearner:
    """Tabular Q-learning on a discretised 15-vector (seeded, epsilon-greedy).

    State: the nearest obstacle to the left (sectors 8, 9), ahead (5, 6, 7) and to the right
    (3, 4), each in ``obstacle_bins`` bins of feature value (fraction of range_max); the bearing
    to the target in ``bearing_bins`` sectors; the target distance in ``distance_bins`` bins.
    Reward: the critic's award (+1, 0, -1, or any finite total of the award components).
    ``learn(x, award, y)`` is called for the judged
    step (its features and outputs); the next state's features arrive with the next
    ``predict`` call, which completes
    ``Q(s, a) += alpha (award + gamma max_a' Q(s', a') - Q(s, a))``; ``end_episode`` completes
    it without the bootstrap term. ``predict`` returns a vector whose unique maximum is the
    chosen action (greedy with random tie-breaking, or random with probability epsilon).
    """

    name = 'qlearning'
    learns = True
    n_clusters = 0
    vigilance = math.nan

    def __init__(self, seed=None, alpha=0.2, gamma=0.9, epsilon=0.1,
                 obstacle_bins=(0.12, 0.3), bearing_bins=8, distance_bins=(0.3,)):
        if not (0.0 < alpha <= 1.0 and 0.0 <= gamma < 1.0 and 0.0 <= epsilon <= 1.0):
            raise ValueError('need 0 < alpha <= 1, 0 <= gamma < 1, 0 <= epsilon <= 1')
        if bearing_bins < 1:
            raise ValueError('bearing_bins must be >= 1')
        self.alpha = float(alpha)
        self.gamma = float(gamma)
        self.epsilon = float(epsilon)
        self.explore = True
        self.obstacle_bins = tuple(float(b) for b in obstacle_bins)
        self.bearing_bins = int(bearing_bins)
        self.distance_bins = tuple(float(b) for b in distance_bins)
        n_obst = len(self.obstacle_bins) + 1
        self.shape_ = (n_obst, n_obst, n_obst, self.bearing_bins, len(self.distance_bins) + 1)
        self.q_ = np.zeros(self.shape_ + (N_ACTIONS,))
        self.rng = np.random.default_rng(seed)
        self.updates_ = 0
        self._pending = None          # (state, action, award) waiting for the next state

    def state(self, x):
        """Discrete state (a tuple index into the Q table) of a 15-vector."""
        x = np.asarray(x, dtype=float)
        left = float(np.min(x[[8, 9]]))
        front = float(np.min(x[[5, 6, 7]]))
        right = float(np.min(x[[3, 4]]))
        bins = [int(np.searchsorted(self.obstacle_bins, v, side='right'))
                for v in (left, front, right)]
        # feature 13 maps the bearing [-pi, pi) to [0, 1); bin b is centred on -pi + ...
        shifted = (float(x[13]) + 0.5 / self.bearing_bins) % 1.0
        bearing = min(int(shifted * self.bearing_bins), self.bearing_bins - 1)
        distance = int(np.searchsorted(self.distance_bins, float(x[12]), side='right'))
        return tuple(bins) + (bearing, distance)

    def _complete(self, next_state):
        s, a, r = self._pending
        self._pending = None
        target = r if next_state is None else r + self.gamma * float(np.max(self.q_[next_state]))
        # Q-learning: Q(s, a) += alpha (r + gamma max Q(s') - Q(s, a))
        self.q_[s + (a,)] += self.alpha * (target - self.q_[s + (a,)])
        self.updates_ += 1

    def predict(self, x):
        s = self.state(x)
        if self._pending is not None:
            self._complete(s)
        q = self.q_[s]
        if self.explore and self.epsilon > 0.0 and self.rng.random() < self.epsilon:
            a = int(self.rng.integers(N_ACTIONS))
        else:
            best = np.flatnonzero(q == q.max())
            a = int(best[0] if best.size == 1 else self.rng.choice(best))
        out = q - q.max() - 1.0
        out[a] = q.max()
        return out

    def learn(self, x, award, y=None):
        if not math.isfinite(award):
            raise ValueError('award must be finite, got %r' % (award,))
        if y is None:
            raise ValueError('qlearning needs the outputs y of the judged step')
        if self._pending is not None:       # two judged steps with no predict between
            self._complete(None)
        self._pending = (self.state(x), int(np.argmax(y)), float(award))
        return None

    def end_episode(self):
        """Complete a waiting update as terminal (no next state)."""
        if self._pending is not None:
            self._complete(None)

    def save(self, path):
        """Write the Q table and the parameters to ``path`` (.npz) atomically."""
        params = dict(alpha=self.alpha, gamma=self.gamma, epsilon=self.epsilon,
                      obstacle_bins=list(self.obstacle_bins), bearing_bins=self.bearing_bins,
                      distance_bins=list(self.distance_bins))
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix='.qlearner-', suffix='.npz', dir=folder)
        try:
            with os.fdopen(fd, 'wb') as f:
                np.savez(f, __kind__=np.array(Q_KIND), __params__=np.array(json.dumps(params)),
                         q=self.q_, updates=np.array(self.updates_))
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path):
        """A QLearner from a file written by ``save`` (ValueError naming the file if not)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data['__kind__']) != Q_KIND:
                    raise ValueError('not a Q table')
                learner = cls(**json.loads(str(data['__params__'])))
                q = np.array(data['q'], dtype=float)
                if q.shape != learner.q_.shape:
                    raise ValueError('Q table of shape %s, expected %s'
                                     % (q.shape, learner.q_.shape))
                learner.q_ = q
                learner.updates_ = int(data['updates'])
        except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError('%s: cannot load a Q-learner: %s' % (path, exc)) from None
        return learner


Q_KIND = 'uhlm_ros.QLearner'


@functools.lru_cache(maxsize=None)
def _current_award_class():
    from uhlm_ros.models import MLPARTRL

    class MLPARTRLCurrentAward(MLPARTRL):
        """MLP-ART-RL where the current award (when non-zero) chooses EBP or EBPP for the
        recognised cluster and replaces the award stored with it (not the paper's rule)."""

        def learn(self, x, award, y=None):
            if award not in (-1, 0, 1):
                raise ValueError('award must be -1, 0 or 1, got %r' % (award,))
            if award == 0 or self.n_clusters_ == 0:
                return super().learn(x, award, y)
            # Make the winner's stored award the current one before the literal procedure
            # reads it; only a recognised (not created) cluster is then trained.
            mlp = self.mlp_
            yy = mlp._forward(np.asarray(x, dtype=float))[-1] if y is None else \
                np.asarray(y, dtype=float)
            winner, dist = self.art_._nearest(yy)
            saved = None
            if winner >= 0:
                saved = self._awards[winner]
                self._awards[winner] = int(award)
            info = super().learn(x, award, y)
            if winner >= 0 and info.created:
                self._awards[winner] = saved    # not recognised: leave its award alone
            return info

    return MLPARTRLCurrentAward


@functools.lru_cache(maxsize=None)
def _target_action_class():
    from uhlm_ros.models import PlainMLPLearner
    from uhlm_ros.models.common import StepInfo

    class PlainMLPTargetAction(PlainMLPLearner):
        """Plain MLP: on +1, EBP toward the one-hot vector of the action taken."""

        def learn(self, x, award, y=None):
            if award not in (-1, 0, 1):
                raise ValueError('award must be -1, 0 or 1, got %r' % (award,))
            if award != 1:
                return StepInfo(branch='idle')
            x = np.asarray(x, dtype=float)
            y = self.mlp_._forward(x)[-1] if y is None else np.asarray(y, dtype=float)
            target = np.zeros(self.mlp_.n_outputs)
            target[int(np.argmax(y))] = 1.0
            self.mlp_._ebp(x, target, self.mlp_.iterations)
            return StepInfo(branch='ebp', trained='ebp')

    return PlainMLPTargetAction


def _model_class(name):
    from uhlm_ros import models
    if name == 'mlp_art_rl_current_award':
        return _current_award_class()
    if name == 'mlp_target_action':
        return _target_action_class()

    return {'mlp_art_rl': models.MLPARTRL, 'mlp_rl': models.MLPRL,
            'mlp': models.PlainMLPLearner}[name]


Q_PARAMETERS = ('alpha', 'gamma', 'epsilon', 'obstacle_bins', 'bearing_bins', 'distance_bins')


def make_learner(name, seed=None, ignore_unknown=False, **hyper):
    """Build the learner ``name`` with model hyper-parameters ``hyper`` (see uhlm_ros.models).

    With ``ignore_unknown`` the hyper-parameters another learner would take are dropped.
    """
    if name not in LEARNERS:
        raise ValueError('learner must be one of %s, got %r' % (LEARNERS, name))
    if name == 'rules':
        return RulesLearner()
    if name == 'random':
        return RandomLearner(seed)
    if name == 'bug2':
        from uhlm_ros.navigation.bug2 import Bug2Learner
        return Bug2Learner()
    if name == 'qlearning':
        unknown = set(hyper) - set(Q_PARAMETERS)
        if unknown and not ignore_unknown:
            raise ValueError('%s takes no parameter %s' % (name, ', '.join(sorted(unknown))))
        return QLearner(seed=seed, **{k: v for k, v in hyper.items() if k in Q_PARAMETERS})
    cls = _model_class(name)
    if not ignore_unknown:
        unknown = set(hyper) - set(model_parameters(name))
        if unknown:
            raise ValueError('%s takes no parameter %s' % (name, ', '.join(sorted(unknown))))
    hyper = {k: v for k, v in hyper.items() if k in model_parameters(name)}
    return ModelLearner(name, cls(n_inputs=N_FEATURES, n_outputs=N_ACTIONS, seed=seed, **hyper))


def model_parameters(name):
    """Names of the hyper-parameters the model behind learner ``name`` takes."""
    if name == 'qlearning':
        return Q_PARAMETERS
    if name not in MODEL_LEARNERS:
        return ()
    cls = _model_class(name)
    skip = {'self', 'n_inputs', 'n_outputs', 'seed'}
    return tuple(p for p in inspect.signature(cls).parameters if p not in skip)


# A variant learner saves the state of the model it extends (it adds a rule, not state).
_BASE = {'mlp_art_rl': 'MLPARTRL', 'mlp_art_rl_current_award': 'MLPARTRL', 'mlp_rl': 'MLPRL',
         'mlp': 'PlainMLPLearner', 'mlp_target_action': 'PlainMLPLearner'}


def load_learner(path, name=None):
    """Restore a learner saved with ``save``; ValueError (naming the file) when it cannot.

    ``name`` picks among the learners that share the saved model's state (an improved variant
    saves its base model's state); without it, or when the file holds another model, the
    paper's learner for that model is returned.
    """
    if name == 'qlearning':
        return QLearner.load(path)
    from uhlm_ros.models.state import load_model, ModelFileError
    try:
        model = load_model(path)
    except ModelFileError:
        try:
            return QLearner.load(path)
        except ValueError:
            pass
        raise
    kind = type(model).__name__
    if name in _BASE and _BASE[name] == kind:
        if name in ('mlp_art_rl_current_award', 'mlp_target_action'):
            model.__class__ = _model_class(name)   # same state, the variant's learning rule
        return ModelLearner(name, model)
    for paper_name in ('mlp_art_rl', 'mlp_rl', 'mlp'):
        if _BASE[paper_name] == kind:
            return ModelLearner(paper_name, model)
    raise ValueError('%s: holds a %s, not a navigation learner' % (path, kind))
