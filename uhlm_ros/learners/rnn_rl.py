"""``rnn_rl``: the paper's RNN-RL, an Elman network trained by EBP/EBPP through truncated time.

The paper (section III.B): "Particular case is learning to predict of events in time. In this
case MLP may be replaced by recurrent neural network (model RNN-RL) dealing with sequences of
patterns, e.g. Elman model [17] with EBP through time."

The actor (``actor``: :class:`ElmanActorConfig`) is an Elman network: 15 inputs, one sigmoid
hidden layer of ``n_hidden`` units whose previous activations come back as a context input, 4
sigmoid outputs. The context is the hidden state of the previous *decision* (model steps are
the network's time steps; rule steps between them do not pass through it), cleared at each
episode's end; ``predict`` advances it (it is called once per decision, the agent's contract).
As in ``uhlm``, the sign of the credit chooses EBP toward ``target`` or EBPP (danger vector =
the output itself) on the executed action's output unit only. *Departure* from "EBP through
time": the error is back-propagated through the last ``bptt`` decisions only (truncated), with
the weights as they are.

The situation encoding, the critic, the credit rule and exploration are the parts of ``uhlm``,
with the same configs, options and departures (:mod:`uhlm_ros.learners.uhlm`); only the
discount's default differs (``gamma`` 0.7, the equal-budget tuning's pick).
"""
import collections
from dataclasses import dataclass

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners import register
from uhlm_ros.learners.actor_critic import ActorCritic, EBPActor, EBPActorConfig
from uhlm_ros.learners.base import N_INPUTS, N_OUTPUTS
from uhlm_ros.learners.credit import CreditConfig
from uhlm_ros.learners.critic import CriticConfig
from uhlm_ros.learners.exploration import ExplorationConfig
from uhlm_ros.learners.situation import SituationConfig
from uhlm_ros.models.mlp import _sigmoid_


@dataclass(frozen=True)
class ElmanActorConfig(EBPActorConfig):
    """The Elman actor of ``rnn_rl`` (the EBP/EBPP fields with their own defaults)."""

    n_hidden: int = spec(10, 'Hidden (and context) units of the Elman network.', min=1,
                         max=1000)
    bptt: int = spec(3, 'Decisions the error is back-propagated through (truncated time, '
                     '1 = no recurrence in training).', min=1, max=100)

    def __post_init__(self):
        if int(self.n_hidden) < 1 or int(self.bptt) < 1 or int(self.iterations) < 1:
            raise ValueError('n_hidden, bptt and iterations must be >= 1')
        super().__post_init__()


class ElmanActor(EBPActor):
    """An Elman network: 15 inputs, a sigmoid hidden layer whose previous activations come back
    as a context input, 4 sigmoid outputs; EBP/EBPP through the last ``bptt`` decisions."""

    def __init__(self, config, rng):
        super().__init__(config)
        h = int(config.n_hidden)

        def init(n_in, n_out):
            # III.A step 1: w = 1/n, with the seeded jitter of the MLP
            return (1.0 + rng.uniform(-config.jitter, config.jitter, (n_in, n_out))) / n_in
        self.w_in_ = init(N_INPUTS, h)
        self.w_ctx_ = init(h, h)
        self.b_h_ = np.zeros(h)
        self.w_out_ = init(h, N_OUTPUTS)
        self.b_out_ = np.zeros(N_OUTPUTS)
        self.end_episode()

    def end_episode(self):
        self._context = np.zeros(int(self.config.n_hidden))
        self._history = collections.deque(maxlen=int(self.config.bptt))  # (x, context before x)

    def hidden_width(self):
        return int(self.config.n_hidden)

    def _hidden(self, x, context):
        z = np.dot(x, self.w_in_)
        z += np.dot(context, self.w_ctx_)
        z += self.b_h_
        return _sigmoid_(z)

    def _step(self, x, context):
        h = self._hidden(x, context)
        return h, _sigmoid_(np.dot(h, self.w_out_) + self.b_out_)

    def act(self, x, commit=True):
        h, y = self._step(x, self._context)
        if commit:
            self._history.append((x, self._context))
            self._context = h
        return y, h

    def memo(self, x):
        window = list(self._history)
        if not window or not np.array_equal(window[-1][0], x):
            window = [(x, np.zeros(int(self.config.n_hidden)))]   # not the last decision
        return window

    def hidden_of(self, x, memo):
        if isinstance(memo, np.ndarray):     # from act: the hidden state just computed
            return memo
        context = memo[-1][1] if memo else self._context
        return self._hidden(x, context)

    def _train(self, x, a, phi_of, scale, window):
        """One EBP/EBPP step through the window (truncated BPTT), phi only on unit a."""
        # The hidden states through the window with the weights as they are (the outputs of
        # the last one only: the error enters there).
        hs = [window[0][1]]
        for x, _ in window:
            hs.append(self._hidden(x, hs[-1]))
        h_last = hs[-1]
        y_a = _sigmoid_(np.dot(h_last, self.w_out_) + self.b_out_)[a]
        phi = np.zeros(N_OUTPUTS)
        phi[a] = phi_of(y_a)
        g_out = np.multiply.outer(h_last, phi)
        delta = h_last * (1.0 - h_last) * (self.w_out_[:, a] * phi[a])   # w_out phi: one unit
        # Gradients summed from the last decision back, as the recursion produces them.
        g_in = g_ctx = g_b = None
        for i in range(len(window), 0, -1):
            x = window[i - 1][0]
            prev = hs[i - 1]
            if g_in is None:
                g_in = np.multiply.outer(x, delta)
                g_ctx = np.multiply.outer(prev, delta)
                g_b = delta.copy()
            else:
                g_in += np.multiply.outer(x, delta)
                g_ctx += np.multiply.outer(prev, delta)
                g_b += delta
            if i > 1:
                delta = prev * (1.0 - prev) * np.dot(self.w_ctx_, delta)
        # III.B: delta_w = a r phi x (a = +1 EBP, -1 EBPP), through time
        step = scale * float(self.config.rate)
        self.w_out_ += step * g_out
        self.b_out_ += step * phi
        self.w_in_ += step * g_in
        self.w_ctx_ += step * g_ctx
        self.b_h_ += step * g_b

    def get_state(self):
        return {'w_in': self.w_in_, 'w_ctx': self.w_ctx_, 'b_h': self.b_h_,
                'w_out': self.w_out_, 'b_out': self.b_out_}

    def set_state(self, state):
        for name, value in state.items():
            old = getattr(self, name + '_')
            value = np.array(value, dtype=float)
            if value.shape != old.shape:
                raise ValueError('%s has shape %s, expected %s' % (name, value.shape, old.shape))
            setattr(self, name + '_', value)


@register('rnn_rl', 'the paper\'s RNN-RL: an Elman actor, EBP/EBPP through truncated time, '
          'the uhlm critic')
class RNNRL(ActorCritic):
    """The Elman actor and the parts of ``uhlm`` (module docstring).

    ``actor``: :class:`ElmanActorConfig`; ``encoding``, ``critic``, ``credit_rule`` and
    ``explorer``: the configs of the shared parts; ``seed``: the Generator of the initial
    weights and of exploration.
    """

    ACTOR = ElmanActor
    PARTS = dict(actor=ElmanActorConfig, **ActorCritic.PARTS)

    def __init__(self, actor=ElmanActorConfig(), encoding=SituationConfig(),
                 critic=CriticConfig(gamma=0.7), credit_rule=CreditConfig(),
                 explorer=ExplorationConfig(), seed=None):
        self._store_params(locals())
        self._check_params()
        self._init_state()
