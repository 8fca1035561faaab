"""Multilayer perceptron with EBP (attraction) and EBPP (repulsion), paper sections III.A/III.B.

Units are sigmoids y = 1 / (1 + exp(-(x W + b))). The paper does not mention biases; every unit
here has one (initialised to 0, trained like a weight from a constant input 1), switch them off
with bias=False. Weights are stored as W[l] of shape (n_in, n_out), so net = x @ W[l] + b[l].

Initialisation (III.A step 1): init='literal' sets every weight to exactly 1/n (n = width of the
previous layer). That is degenerate: all units of a layer get identical weights, identical
outputs and identical deltas, so they stay identical forever and the layer acts as one unit.
init='jitter' (default) uses (1 + u) / n with u ~ U(-jitter, +jitter) from the seeded Generator.

EBPP sign analysis (a = -1, delta_w = a r phi_j x_i): at the output layer a weight moves by
-r phi_j x_i, so y_j moves in the direction of -phi_j. Repelling y_j from d_j needs
sign(phi_j) = sign(d_j - y_j).
  - 'reciprocal' phi_j = k y(1-y) / (d_j - y_j) has that sign: it repels, more strongly the
    closer y is to d, and blows up as y -> d (|phi| -> inf); at d == y the paper's phi = k > 0
    pushes y_j down. 'reciprocal-clipped' floors |d - y| at `clip` (keeps the sign; tie -> +1).
  - 'gaussian' phi_j = k y(1-y) exp(-(d-y)^2 / (2 sigma^2)) is always > 0, so a = -1 pushes
    every output DOWN whatever d is: it repels only outputs below their danger value and
    attracts those above it. Kept selectable as the paper's literal form.
  - 'gaussian-signed' (default) multiplies the Gaussian by sign(d - y) with sign(0) := +1 (the
    same tie rule as the paper's phi = k at d == y: an output exactly on the danger value is
    pushed down). It repels every component, most strongly near the danger vector.

Presynaptic factor: the paper writes x'_i, "derivative of the activation function of neuron i".
Standard EBP (the gradient of 0.5 sum (d - y)^2) uses the presynaptic OUTPUT x_i, which is the
default presynaptic='output'. presynaptic='literal' uses x_i (1 - x_i) for sigmoid units and 1
for the input layer (identity units); the bias always uses its constant input 1.
"""
import numpy as np

from uhlm_ros.models.common import (
    check_award, check_batch, check_choice, check_positive_int, check_real, check_vector,
    make_rng, nest, StepInfo, store_params, unnest)
from uhlm_ros.models.state import model_kind, save_model

EBPP_VARIANTS = ('gaussian-signed', 'gaussian', 'reciprocal', 'reciprocal-clipped')
INITS = ('jitter', 'literal')
PRESYNAPTIC = ('output', 'literal')
# the MLP's constructor arguments that a paper model keeps as its own (the EBPP ones aside)
MLP_ARGS = ('n_inputs', 'n_outputs', 'hidden', 'rate', 'iterations', 'init', 'jitter',
            'presynaptic', 'bias', 'seed')


def ebp_phi(y, d):
    """Output error signal of classic EBP (award a = +1)."""
    y = np.asarray(y, dtype=np.float64)
    # III.B EBP: phi_j = y_j (1 - y_j) (d_j - y_j)
    return y * (1.0 - y) * (np.asarray(d, dtype=np.float64) - y)


def ebpp_phi(y, d, variant='gaussian-signed', k=1.0, sigma=0.2, clip=0.05):
    """Output error signal of EBPP (award a = -1) for one of EBPP_VARIANTS (see module doc)."""
    y = np.asarray(y, dtype=np.float64)
    diff = np.asarray(d, dtype=np.float64) - y
    deriv = y * (1.0 - y)
    if variant in ('gaussian', 'gaussian-signed'):
        # III.B EBPP, Gaussian variant: phi_j = k y(1-y) exp(-(d-y)^2 / (2 sigma^2));
        # 'gaussian-signed' (not in the paper) times sign(d - y), sign(0) := +1, so a=-1 repels
        d = np.broadcast_to(np.asarray(d, dtype=np.float64), np.shape(y))
        phi = _gaussian_phi(np.atleast_1d(y), np.atleast_1d(d), k, sigma,
                            variant == 'gaussian-signed')
        return phi.reshape(np.shape(y))
    if variant == 'reciprocal':
        # III.B EBPP, reciprocal variant: phi_j = k y(1-y) / (d-y); phi_j = k where d_j == y_j
        nonzero = diff != 0.0
        out = np.full(np.shape(diff), float(k))
        np.divide(k * deriv, diff, out=out, where=nonzero)
        return out
    if variant == 'reciprocal-clipped':
        # reciprocal variant with |d - y| floored at clip (sign kept, sign(0) := +1)
        sign = np.where(diff >= 0.0, 1.0, -1.0)
        return sign * k * deriv / np.maximum(np.abs(diff), clip)
    raise ValueError('EBPP variant must be one of %s, got %r'
                     % (', '.join(EBPP_VARIANTS), variant))


def _sigmoid_(z):
    """In-place logistic function 1 / (1 + exp(-z)) = 0.5 + 0.5 tanh(z / 2) (never overflows)."""
    z *= 0.5
    np.tanh(z, out=z)
    z *= 0.5
    z += 0.5
    return z


def _gaussian_phi(y, d, k, sigma, signed):
    """Gaussian EBPP phi with few temporaries (same values as ebpp_phi)."""
    diff = d - y
    diff += 0.0                                   # -0.0 -> +0.0, so sign(0) is +1
    phi = diff * diff
    phi *= -0.5 / (sigma * sigma)
    np.exp(phi, out=phi)
    phi *= y
    phi *= k - k * y
    if signed:
        np.copysign(phi, diff, out=phi)
    return phi


@model_kind
class MLP:
    """Sigmoid multilayer perceptron trained online by EBP and EBPP (one pattern at a time)."""

    _kind = 'MLP'

    def __init__(self, n_inputs, n_outputs, hidden=(8,), rate=0.5, iterations=1, init='jitter',
                 jitter=0.5, ebpp_variant='gaussian-signed', k=1.0, sigma=0.2, clip=0.05,
                 presynaptic='output', bias=True, seed=None):
        self.n_inputs = check_positive_int('n_inputs', n_inputs)
        self.n_outputs = check_positive_int('n_outputs', n_outputs)
        if isinstance(hidden, (int, np.integer)):
            hidden = (hidden,)
        self.hidden = tuple(check_positive_int('hidden layer width', h) for h in hidden)
        self.rate = check_real('rate', rate, minimum=0.0)
        self.iterations = check_positive_int('iterations', iterations)
        self.init = check_choice('init', init, INITS)
        self.jitter = check_real('jitter', jitter, minimum=0.0)
        self.ebpp_variant = check_choice('ebpp_variant', ebpp_variant, EBPP_VARIANTS)
        self.k = check_real('k', k, minimum=0.0, strict=True)
        self.sigma = check_real('sigma', sigma, minimum=0.0, strict=True)
        self.clip = check_real('clip', clip, minimum=0.0, strict=True)
        self.presynaptic = check_choice('presynaptic', presynaptic, PRESYNAPTIC)
        self.bias = bool(bias)
        self.seed = seed
        self.rng_ = make_rng(seed)
        sizes = (self.n_inputs,) + self.hidden + (self.n_outputs,)
        self.weights_ = []
        self.biases_ = []
        for n_in, n_out in zip(sizes[:-1], sizes[1:]):
            # III.A step 1: w = 1/n, n = number of neurons of the previous layer
            w = np.full((n_in, n_out), 1.0 / n_in)
            if self.init == 'jitter':
                w *= 1.0 + self.rng_.uniform(-self.jitter, self.jitter, size=(n_in, n_out))
            self.weights_.append(w)
            self.biases_.append(np.zeros(n_out))

    # -- inference -----------------------------------------------------------------------
    def _forward(self, x):
        """Activations of every layer for one checked input vector (acts[0] is x)."""
        acts = [x]
        for w, b in zip(self.weights_, self.biases_):
            z = np.dot(x, w)
            z += b
            x = _sigmoid_(z)
            acts.append(x)
        return acts

    def forward(self, x):
        """Outputs for one input vector (n_inputs,) or a batch (m, n_inputs); no state change."""
        if np.ndim(x) == 1:
            return self._forward(check_vector('x', x, self.n_inputs))[-1]
        arr, _ = check_batch('x', x, self.n_inputs)
        out = arr
        for w, b in zip(self.weights_, self.biases_):
            out = _sigmoid_(out @ w + b)
        return out

    predict = forward

    # -- learning ------------------------------------------------------------------------
    def _backward(self, acts, phi, scale):
        """Apply delta_w_ij = scale * phi_j * x_i layer by layer, phi back-propagated."""
        # III.B: delta_w_ij = a r phi_j x'_i (scale = a r); hidden phi back-propagated as in EBP
        literal = self.presynaptic == 'literal'
        for layer in range(len(self.weights_) - 1, -1, -1):
            w = self.weights_[layer]
            pre = acts[layer]
            if layer > 0:
                # EBP hidden layer: phi_h = h (1 - h) sum_j w_hj phi_j (weights before update)
                deriv = 1.0 - pre
                deriv *= pre
                phi_prev = np.dot(w, phi)
                phi_prev *= deriv
                if literal:
                    pre = deriv
            elif literal:
                pre = np.ones_like(pre)
            sphi = phi * scale
            w += np.multiply.outer(pre, sphi)
            if self.bias:
                self.biases_[layer] += sphi
            if layer > 0:
                phi = phi_prev

    def _check_iterations(self, iterations):
        if iterations is None:
            return self.iterations
        return check_positive_int('iterations', iterations)

    def ebp(self, x, d, iterations=None):
        """Attract the output for x toward target d by `iterations` online EBP steps."""
        x = check_vector('x', x, self.n_inputs)
        d = check_vector('d', d, self.n_outputs)
        self._ebp(x, d, self._check_iterations(iterations))

    def _ebp(self, x, d, iterations):
        for _ in range(iterations):
            acts = self._forward(x)
            y = acts[-1]
            # III.B EBP output layer: phi_j = y_j (1 - y_j) (d_j - y_j)
            phi = d - y
            phi *= y * (1.0 - y)
            self._backward(acts, phi, self.rate)

    def ebpp(self, x, d, iterations=None):
        """Repel the output for x from the danger vector d by `iterations` EBPP steps (a=-1)."""
        x = check_vector('x', x, self.n_inputs)
        d = check_vector('d', d, self.n_outputs)
        self._ebpp(x, d, self._check_iterations(iterations))

    def _ebpp(self, x, d, iterations):
        variant = self.ebpp_variant
        gaussian = variant in ('gaussian', 'gaussian-signed')
        for _ in range(iterations):
            acts = self._forward(x)
            if gaussian:
                phi = _gaussian_phi(acts[-1], d, self.k, self.sigma, variant == 'gaussian-signed')
            else:
                phi = ebpp_phi(acts[-1], d, variant, self.k, self.sigma, self.clip)
            # III.B: delta_w = a r phi x with a = -1
            self._backward(acts, phi, -self.rate)

    def train(self, x, d, award, iterations=None):
        """Award +1 -> EBP toward d, -1 -> EBPP away from d, 0 -> nothing. Returns the mode."""
        award = check_award(award)
        if award == 1:
            self.ebp(x, d, iterations)
            return 'ebp'
        if award == -1:
            self.ebpp(x, d, iterations)
            return 'ebpp'
        return None

    # -- persistence ---------------------------------------------------------------------
    def get_params(self):
        """Constructor arguments (JSON-friendly; a Generator seed is stored as None)."""
        return {
            'n_inputs': self.n_inputs, 'n_outputs': self.n_outputs, 'hidden': list(self.hidden),
            'rate': self.rate, 'iterations': self.iterations, 'init': self.init,
            'jitter': self.jitter, 'ebpp_variant': self.ebpp_variant, 'k': self.k,
            'sigma': self.sigma,
            'clip': self.clip, 'presynaptic': self.presynaptic, 'bias': self.bias,
            'seed': self.seed if isinstance(self.seed, int) else None}

    def _get_state(self):
        state = {}
        for i, (w, b) in enumerate(zip(self.weights_, self.biases_)):
            state['W%d' % i] = w
            state['b%d' % i] = b
        return state

    def _set_state(self, state):
        for i in range(len(self.weights_)):
            w, b = state['W%d' % i], state['b%d' % i]
            if w.shape != self.weights_[i].shape or b.shape != self.biases_[i].shape:
                raise ValueError('layer %d has shape %s, expected %s'
                                 % (i, w.shape, self.weights_[i].shape))
            self.weights_[i] = np.array(w, dtype=np.float64)
            self.biases_[i] = np.array(b, dtype=np.float64)

    def save(self, path):
        """Write the model atomically to one versioned .npz file."""
        save_model(self, path)


def mlp_of(model, ebpp=False):
    """The MLP of a paper model from its stored parameters (the EBPP ones with ``ebpp``)."""
    extra = dict(ebpp_variant=model.ebpp, k=model.k, sigma=model.sigma, clip=model.clip) \
        if ebpp else {}
    return MLP(**{name: getattr(model, name) for name in MLP_ARGS}, **extra)


def mlp_args(mlp):
    """The MLP_ARGS of ``mlp.get_params()`` (JSON-friendly), in that order."""
    params = mlp.get_params()
    return {key: params[key] for key in MLP_ARGS}


class MLPState:
    """Mixin: the learned state of a paper model is that of its MLP (``mlp_``) alone."""

    def _get_state(self):
        return nest('mlp', self.mlp_._get_state())

    def _set_state(self, state):
        self.mlp_._set_state(unnest('mlp', state))


@model_kind
class PlainMLPLearner(MLPState):
    """The paper's comparison: 'MLP without ART, memory and punishment'.

    learn(x, award, y): on award +1, EBP toward the output y actually produced for x (default:
    the current output); on 0 or -1 nothing. Branches: 'ebp', 'idle'.
    """

    _kind = 'PlainMLPLearner'

    def __init__(self, n_inputs, n_outputs, hidden=(10,), rate=0.5, iterations=1,
                 init='jitter', jitter=0.5, presynaptic='output', bias=True, seed=None):
        store_params(self, locals())
        self.mlp_ = mlp_of(self)

    def predict(self, x):
        """MLP output for x; no state change."""
        return self.mlp_.forward(x)

    def learn(self, x, award, y=None):
        """One step for the input x judged by `award`; y is the output produced for x."""
        award = check_award(award)
        x = check_vector('x', x, self.mlp_.n_inputs)
        if award != 1:
            return StepInfo(branch='idle')
        y = self.mlp_._forward(x)[-1] if y is None else check_vector('y', y, self.mlp_.n_outputs)
        self.mlp_._ebp(x, y.copy(), self.mlp_.iterations)
        return StepInfo(branch='ebp', trained='ebp')

    def get_params(self):
        """Constructor arguments (JSON-friendly)."""
        return mlp_args(self.mlp_)

    def save(self, path):
        """Write the model atomically to one versioned .npz file."""
        save_model(self, path)


__all__ = ['EBPP_VARIANTS', 'MLP', 'PlainMLPLearner', 'ebp_phi', 'ebpp_phi']
