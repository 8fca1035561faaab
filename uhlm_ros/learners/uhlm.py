"""``uhlm``: MLP-ART-RL as an actor-critic, keeping the paper's parts.

The paper (section III.B) says "We use in this paper last kind of RL", the actor-critic. Here:

* **Actor**: the paper's MLP (15 inputs, sigmoid units) trained by EBP (attraction) and EBPP
  (repulsion), either phi variant (``ebpp``), ``iterations`` 1 or 5. Its outputs choose the
  action (argmax), with an exploration schedule: a seeded random action with probability
  ``exploration * exploration_decay ** episode`` (never below ``exploration_min``) while learning.
* **Critic**: ART-2 (section III.A: Euclidean winner, radius = vigilance, running-mean centres)
  clusters *situations*: the 15-vector inputs (``situation='inputs'``) or the MLP's hidden
  features (``'hidden'``). With ``adaptive_vigilance`` the paper's rule adapts the radius
  (r = d when the step brings no award, or when the previous step created a cluster with the
  same award; a cluster is created only for an awarded step), else the radius is fixed and a
  full ART-2 (``max_clusters``) lets the nearest cluster capture. Each cluster keeps an
  **award memory** (the mean award seen in it, the paper's stored award) and a **TD(0) value V**.
* **Credit**: "outputs of MLP must be obtained in previous step": ``learn(x, award, y)`` gets
  the judged decision's record and opens a transition (cluster c, executed action a = argmax y).
  Model steps are not consecutive (rule steps happen between them), so the interval between two
  decisions is one semi-MDP transition: the awards of the k steps in it are summed discounted,
  ``R = sum_i gamma^i r_i`` (``award_only`` brings the rule steps' awards), and the next
  decision (``predict``) completes it with the bootstrap ``gamma^k V(c')``:
  ``delta = R + gamma^k V(c') - V(c)``, ``V(c) += value_rate * delta`` (TD(0));
  ``end_episode`` completes it with V(terminal) = 0. A side choice at a hit point therefore gets
  credit for the whole detour.
* **Actor update**: the sign of delta chooses attraction or repulsion of the *executed action's
  output unit only*: delta > 0: EBP toward d = y with d_a = ``target`` (the other units' error
  is zero); delta < 0: EBPP on unit a with the danger vector d = y (phi masked to unit a), which
  lowers y_a. With ``credit='scaled'`` the learning rate is multiplied by min(|delta|, 1)
  (``'sign'``: the paper's fixed rate).
* **Replay**: on an award-free step (award 0, e.g. a turn in place) the cluster's stored award
  stands in for the missing one (``replay``), the paper's use of the award memory.

Awards are real numbers (the critic's components); nothing here assumes +-1.

Model-zone options (every default reproduces the learner above exactly). The paper
says "this proposed model was used at enough distance between robot and any obstacle and the
simple rules were used near the obstacles"; it says nothing about exploration or about how the
model and the rules share a decision, so these are choices of ours:

* ``decisions``: the agent names each decision before ``predict`` (``note_decision``: ``hit``,
  the side at a hit point, or ``band``, early steering) with the rule base's own action;
  ``'hit'`` or ``'band'`` answers only that kind (``predict`` returns None for the other, a rule
  step whose award still enters the running transition), and then only that decision's
  actions compete (at a hit the two sides, in the band keep / left / right);
* ``rule_prior``: a margin added to the rule's own action's output: a fresh actor (outputs
  within about 0.03 of each other) follows the rules until credit moves it by more;
* ``try_alternatives``: count-based exploration instead of (or beside) the random schedule:
  at a recognised situation cluster where the rule's action was taken that many times, each
  alternative is tried once (counted when asked, so a choice the agent refuses is not retried);
* ``value_init='first'``: a new cluster's V is its first return and the actor is not credited
  on that transition (no baseline yet; with V = 0 and a step cost every first action looks bad);
* ``returns='episode'``: a decision is credited with the discounted return to the end of the
  episode (Monte Carlo, every later award, no bootstrap) instead of the semi-MDP TD(0) target.

Maze options (every default reproduces the learner above exactly). In a maze a wrong
side at a hit point costs a dead end or a loop, i.e. the episode, so the side is worth learning
there; the rule base stays the prior and exploration is spent only where it failed:

* ``trial_when='bad'``: the count-based trial of the other side happens only at a recognised
  cluster whose value V is below ``bad_value`` (award units): a situation whose outcomes were
  bad. With the maze critic (a goal award, ``sweep.MAZE``) a V below 0 means the returns seen
  from there mostly missed the goal; where the rules are right nothing is tried. The paper's
  award memory ("the award stored for the cluster") is what decides where to look.
* ``credit_margin``: the actor (EBP / EBPP of the executed unit, chosen by the sign of delta, as
  before) is credited only when ``|delta| > credit_margin``: a return that differs from the
  cluster's value by a few steps of noise does not repel the rule's side (without the margin,
  noise around delta = 0 crosses the prior margin), a dead end or a missed goal does.
* ``trials_per_episode``: at most that many count-based trials in one episode (0: no limit).
  Every decision of an episode shares the episode's outcome under Monte Carlo returns; with one
  trial per episode a changed outcome is the trial's (one perturbation at a time).
* ``goal_weight``: the factor on the goal distance and bearing inputs (x[12], x[13]) in the
  *situation* vector ART-2 clusters (``situation='inputs'``; the actor's inputs are unchanged).
  Two hit points of a maze with alike sector readings lie at different goal distances and
  bearings; with weight w a difference of 1/w in those inputs is worth a full unit of radius,
  so they fall into different clusters at the same vigilance. 1: the paper's inputs as they are.

Place situations and a side-against-side test (every default reproduces the learner above
exactly). Hit-point situations of the 15-vector *fragment*: on ``narrows`` 13 clusters of
1-6 visits each, so few situations are seen often enough to learn. In a static world the right
side at a hit point depends on where the hit is:

* ``situation='place'``: **a departure from the paper's inputs.** The paper's situations are
  its inputs, "the laser and the goal direction" (section IV: 12 distances, the distance and
  direction to the target, the robot's direction); here ART-2 clusters the *place* of a
  decision instead: the robot's position relative to the goal in the odom frame divided by
  ``place_scale`` (the arena's size; each coordinate clipped to [-1, 1]), the direction of the
  wall (the nearest of the 12 sectors, turned into the odom frame) and the goal's direction in
  the odom frame, the two directions as unit vectors (cos, sin) times ``direction_weight``:
  ``s = (dx / L, dy / L, w cos(wall), w sin(wall), w cos(goal), w sin(goal))``. With the
  vigilance of the order of a hit region over the arena (0.1-0.2 on a 12 m arena), one hit
  region of a maze is one cluster. The agent hands the pose and goal over before ``predict``
  (``note_place``); without them (a caller that does not) the place is rebuilt from the
  15-vector (distance x[12] times the features' default scale 10 m, direction yaw x[14] +
  bearing x[13]: exact within 10 m of the goal, clipped beyond). A non-finite pose or goal is
  not used (the rebuilt place stands in). The actor's inputs stay the paper's 15-vector.
* ``baseline='other_side'``: the actor's credit compares the executed action's return with
  the mean return of the other side(s) *tried in the same cluster* (delta_actor = G - max_b
  mean G(c, b)), not with the cluster's value V: a long but correct way (the rule's side times
  out now and then) is not repelled when the other side, tried, did worse; an alternative that
  reached the goal where the rule's side did not is attracted. Before any other side was tried
  at the cluster the actor is not credited (nothing to compare with; V is still learned and
  still triggers the trial, ``trial_when='bad'``). ``'value'``: delta = G - V(c) (the TD
  error). The mean returns per cluster and action (``side_sums_``, ``side_counts_``) are
  the paper's award memory kept per executed action.
* ``memory_choice``: at a recognised cluster where two or more of the decision's actions were
  tried, the one with the best mean return is taken when it leads the next by more than
  ``credit_margin`` (the award memory chooses; elsewhere the actor with its rule prior). The
  actor sees the 15-vector, which is alike at two hit points with alike readings, so EBP / EBPP
  for one place moves its choice at the other; the per-place memory does not. A
  simplification of ours beside the paper's actor (it is the paper's stored award per cluster
  used to act), off by default.

The map memory (obstacle points remembered across episodes for ``rules: map``) is not the
learner's: it is a model of the world the agent keeps beside the episode map
(:mod:`uhlm_ros.navigation.map_memory`). The learner chooses actions.
"""
from dataclasses import dataclass

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners import register
from uhlm_ros.learners.actor_critic import (ActorCritic, ebp_spec, EBPActor,
                                            EBPActorConfig, learned_attribute)
from uhlm_ros.learners.base import N_INPUTS, N_OUTPUTS
from uhlm_ros.learners.credit import CreditConfig
from uhlm_ros.learners.critic import CriticConfig
from uhlm_ros.learners.exploration import ExplorationConfig
from uhlm_ros.learners.situation import SituationConfig
from uhlm_ros.models import MLP
from uhlm_ros.models.common import check_positive_int, check_real


@dataclass(frozen=True)
class MLPActorConfig(EBPActorConfig):
    """The MLP actor of ``uhlm``."""

    rate: float = ebp_spec('rate', 2.0)
    k: float = ebp_spec('k', 0.2)
    target: float = ebp_spec('target', 1.0)
    jitter: float = ebp_spec('jitter', 2.0)
    hidden: tuple = spec((10,), 'Hidden layer sizes of the actor.', min=1)
    init_gain: float = spec(3.0, 'Factor on the initial input-layer weights (1 + u) / n (1: the '
                            'paper\'s III.A step 1; larger: features that depend on the '
                            'inputs).', min=1e-3, max=1000.0)
    centre_inputs: bool = spec(True, 'The actor sees 2x - 1 instead of x (features in [0, 1]).')
    train_hidden: bool = spec(True, 'EBP/EBPP of the executed unit reaches the hidden layer '
                              'too; false: the output layer only (the other units stay as they '
                              'are).')

    def __post_init__(self):
        for h in tuple(self.hidden):
            check_positive_int('hidden layer width', h)
        super().__post_init__()
        check_real('init_gain', self.init_gain, minimum=0.0, strict=True)


class MLPActor(EBPActor):
    """The paper's MLP (15 inputs, sigmoid units, 4 outputs) as the actor."""

    def __init__(self, config, rng):
        super().__init__(config)
        self.mlp_ = MLP(N_INPUTS, N_OUTPUTS, hidden=tuple(config.hidden), rate=config.rate,
                        iterations=config.iterations, jitter=config.jitter,
                        ebpp_variant=config.ebpp, k=config.k, sigma=config.sigma, seed=rng)
        self.mlp_.weights_[0] *= float(config.init_gain)     # the input layer only

    def hidden_width(self):
        return int(tuple(self.config.hidden)[-1])

    def memo(self, x):
        return None

    def _in(self, x):
        # centred inputs 2x - 1 (features are in [0, 1]); the paper feeds x as it is
        return 2.0 * x - 1.0 if self.config.centre_inputs else x

    def act(self, x, commit=True):
        return self.mlp_._forward(self._in(x))[-1], None

    def hidden_of(self, x, memo):
        return self.mlp_._forward(self._in(x))[-2]

    def _train(self, x, a, phi_of, scale, memo):
        mlp = self.mlp_
        acts = mlp._forward(self._in(x))
        phi = np.zeros(N_OUTPUTS)
        phi[a] = phi_of(acts[-1][a])
        step = mlp.rate * scale
        if self.config.train_hidden:
            mlp._backward(acts, phi, step)
            return
        # output layer only: the other units' weights and the shared features stay as they are
        sphi = phi * step
        mlp.weights_[-1] += np.multiply.outer(acts[-2], sphi)
        mlp.biases_[-1] += sphi

    def get_state(self):
        return self.mlp_._get_state()

    def set_state(self, state):
        self.mlp_._set_state(state)


@register('uhlm', 'MLP-ART-RL as an actor-critic: ART-2 situations with TD values, the TD '
          'error\'s sign chooses EBP or EBPP of the executed unit')
class UHLM(ActorCritic):
    """MLP actor + the ART-2 situation critic (module docstring)."""

    ACTOR = MLPActor
    PARTS = dict(actor=MLPActorConfig, **ActorCritic.PARTS)
    mlp_ = learned_attribute('actor_', 'mlp_')

    def __init__(self, actor=MLPActorConfig(), encoding=SituationConfig(), critic=CriticConfig(),
                 credit_rule=CreditConfig(), explorer=ExplorationConfig(), seed=None):
        self._store_params(locals())
        self._check_params()
        self._init_state()
