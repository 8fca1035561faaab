"""``uhlm``: MLP-ART-RL as an actor-critic, keeping the paper's parts.

The paper (section III.B): "Well known are especially Q-learning algorithm and actor-critic
architectures [16]. We use in this paper last kind of RL." ``uhlm`` is that actor-critic: an
actor and four parts, each with one job and its own config
(:mod:`uhlm_ros.learners.actor_critic`). Their fields are the learner's parameters under flat
names (``learners.make('uhlm', gamma=0.99, situation='place')``); each default gives the
learner below with its options off. Awards are real numbers (the critic node's components);
nothing assumes +-1. A *departure* is named next to the paper's sentence it departs from.

Actor (``actor``: :class:`MLPActorConfig`)
    "Model 1 may be viewed as the model for producing the actions like response to any
    situation described by input vector got from sensors"; "Actions of robot were provided by
    4 outputs of MLP" (section IV). An MLP of 15 inputs, ``hidden`` sigmoid layers and 4
    outputs; the argmax of the outputs is the action.

    * "In MLP let the weights of connections equal to 1/n" (III.A step 1). *Departure*: the
      weights are (1 + u) / n with seeded u ~ U(-``jitter``, ``jitter``), the input layer's
      times ``init_gain``, and the actor sees centred inputs 2x - 1 (``centre_inputs``): with
      1/n the outputs hardly depend on the input. ``jitter=0``, ``init_gain=1`` and
      ``centre_inputs=False`` give the paper's initial weights and inputs. *Departure*: every
      unit has a bias (initialised to 0, trained like a weight); the paper mentions none.
    * "Positive award causes the interpretation of output of model 1 as attractive output
      vector ... and the punishment is corresponding with repulsive output vector": EBP,
      phi_j = y_j (1 - y_j) (d_j - y_j), attracts; EBPP (a phi of III.B, ``ebpp``, ``k``,
      ``sigma``) repels; rate ``rate``, ``iterations`` steps per credit ("e.g. for 1 or 5",
      section IV). *Departure*: only the executed action's output unit is trained (the other
      units' phi is zero), toward d_a = ``target`` or away from the danger vector d = y ("After
      action of model 2 the output vector of MLP becomes target vector (positive or
      negative)"), which lowers y_a. ``train_hidden=False``: the output layer only.

Situation encoding (``encoding``: :class:`~uhlm_ros.learners.situation.SituationConfig`)
    What the critic's ART-2 clusters. In MLP-ART-RL ART-2 clusters the MLP's outputs: "Create
    new cluster (output neuron) for ART-2 with center equal target output vector of MLP".
    *Departure*: it clusters situations, one per decision:

    * ``situation='inputs'``: the 15-vector, "information from 12 distance sensors around
      body, the distance from target, the direction to target and the direction of robot"
      (section IV), the goal distance and bearing (x[12], x[13]) times ``goal_weight`` (1: as
      they are; the actor's inputs stay unchanged);
    * ``'hidden'``: the MLP's last hidden layer, the "secondary feature space" of III.A ("MLP
      provides conversion of primary feature space to secondary feature space with lower
      dimension");
    * ``'place'``, *a departure from* "the input vector of MLP have length 15 and consists of
      information from 12 distance sensors around body, the distance from target, the
      direction to target and the direction of robot": ART-2 clusters where the decision is
      taken, ``s = (dx / L, dy / L, w cos(wall), w sin(wall), w cos(goal), w sin(goal))``: the
      position relative to the goal in the odom frame over ``place_scale`` L (each coordinate
      clipped to [-1, 1]), the direction of the nearest of the 12 sectors and the goal's
      direction in the odom frame, as unit vectors times ``direction_weight`` w. In a static
      world the right side at a hit point depends on where the hit is, and hit points
      clustered by their readings fragment into many clusters of few visits each. The agent
      notes the pose and the true goal before ``predict`` (``note_place``); without them (or
      with one that is not finite) the place is rebuilt from the 15-vector (distance x[12]
      times the features' default scale 10 m, direction yaw x[14] + bearing x[13]: exact
      within 10 m of the goal, clipped beyond). The actor's inputs stay the 15-vector.

Critic (``critic``: :class:`~uhlm_ros.learners.critic.CriticConfig`)
    "The model 2 is critic producing positive or negative award (the punishment) with respect
    to output of model 1." ART-2 as in III.A: "the algorithm selects the output neuron-winner
    with minimal distance. If the distance for the neuron-winner is more than defined a
    vigilance threshold or radius of cluster R, the new cluster is created", else
    "w_im = w_im + (y_i - w_im) / (1 + N_m)".

    * The radius is ``vigilance``. ``adaptive_vigilance``: the MLP-ART-RL rule, "If in
      previous step new cluster was created with same award Then r = minimal value of outputs
      of ART-2 Else If award or punishment is detected Then ... Create new cluster ... Else
      r = minimal value of outputs of ART-2". *Departure* (the default): the radius stays
      fixed, and once ``max_clusters`` exist the nearest cluster captures.
    * Award memory: "Create new record in memory ... Store target output vector and award in
      new record"; "Search recognized cluster (record) in memory and read the award". On an
      award-free step (award 0) the cluster's stored award stands in for the missing one
      (``replay``). *Departure*: the stored award is the mean of every award seen in the
      cluster, not the award of the step that created it; the mean return of each action
      executed there is kept too (``side_sums_``, ``side_counts_``).
    * *Departure* from "Search recognized cluster (record) in memory and read the award. If
      award is positive Then Train MLP with EBP Else Train MLP with EBPP": each cluster learns
      a value V from the returns of the decisions taken in it, and V, not the stored award,
      judges the actor (Credit below). ``returns='td'``: TD(0) on semi-MDP transitions,
      ``delta = R + gamma^k V(c') - V(c)``, ``V(c) += value_rate delta``; ``'episode'``: the
      discounted return to the end of the episode (Monte Carlo: every later award, no
      bootstrap). A new cluster's V is 0, or its first return (``value_init='first'``; the
      actor is then not credited on that transition: no baseline yet).
    * Transitions: "it is needed to introduce any delay between calculation of output of MLP
      and detection of award or punishment or outputs of MLP must be obtained in previous
      step". ``learn(x, award, y)`` gets the judged decision's record and opens a transition
      (cluster c, executed action a = argmax y). The model decides only away from obstacles
      ("this proposed model was used at enough distance between robot and any obstacle and the
      simple rules were used near the obstacles", section IV), so two decisions are k >= 1
      steps apart: one semi-MDP transition. Its awards are summed discounted,
      ``R = sum_i gamma^i r_i`` (``award_only`` brings the rule steps' awards;
      ``semi_mdp=False``: one-step TD between decisions), and the next decision (``predict``)
      completes it with the bootstrap ``gamma^k V(c')``, ``end_episode`` with V = 0. A side
      choice at a hit point so gets credit for the whole detour.

Credit (``credit_rule``: :class:`~uhlm_ros.learners.credit.CreditConfig`)
    "If award is positive Then Train MLP with EBP Else Train MLP with EBPP", with "a is value
    of award, 1 or -1" in ``Delta w_ij = a r phi_j x'_i``.

    * *Departure*: the sign of the credit chooses EBP (credit > 0) or EBPP (credit < 0) of the
      executed unit. The credit is the TD error delta (``baseline='value'``), or the return
      against the best mean return of the other side(s) executed at the same cluster
      (``'other_side'``: a long but right way is not repelled when the other side, tried, did
      worse; before another side was tried there, no credit).
    * ``credit='sign'``: a = +-1, the paper's fixed rate; ``'scaled'``: the rate times
      min(|credit|, 1).
    * ``credit_margin``: the actor is credited only when |credit| exceeds it, so a few steps of
      noise do not repel the rule's side (0: every non-zero credit, the paper's sign rule).

Exploration (``explorer``: :class:`~uhlm_ros.learners.exploration.ExplorationConfig`)
    The paper says nothing about exploration, nor about how the model and the rules share a
    decision beyond "this proposed model was used at enough distance between robot and any
    obstacle and the simple rules were used near the obstacles"; each option is a choice of
    ours:

    * a seeded random action with probability ``exploration * exploration_decay ** episode``
      (at least ``exploration_min``) while learning (``explore``);
    * ``decisions``: the agent names each decision before ``predict`` (``note_decision``:
      ``'hit'``, the side at a hit point, or ``'band'``, early steering, with the rule base's
      own action). ``'hit'`` or ``'band'`` takes only that kind (``predict`` returns None for
      the others: rule steps whose awards still enter the running transition), and only that
      decision's actions compete;
    * ``rule_prior``: a margin added to the rule's own action's output, so a fresh actor
      (outputs within about 0.03 of each other) follows the rules until credit moves it by
      more;
    * ``try_alternatives``: count-based trials: at a recognised cluster where the rule's
      action was taken that many times, each alternative is tried once (counted when asked, so
      a choice the agent refuses is not retried); ``trial_when='bad'``: only where V is below
      ``bad_value``, a situation whose outcomes were bad; at most ``trials_per_episode`` per
      episode (0: no limit), so an episode's outcome judges one change;
    * ``memory_choice``: at a recognised cluster where two or more of the decision's actions
      were tried, the one of the best mean return is taken when it leads the next by more than
      ``credit_margin``. *A simplification of ours beside the paper's actor*: the paper's
      stored award per cluster, used to act. The actor sees the 15-vector, alike at two hit
      points with alike readings, so EBP or EBPP for one place moves its choice at the other;
      the per-place memory does not.

The map memory (obstacle points remembered across episodes for ``rules: map``) is not the
learner's: it is a model of the world the agent keeps beside the episode map
(:mod:`uhlm_ros.navigation.map_memory`).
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
    """The MLP actor and the shared parts (module docstring).

    ``actor``: :class:`MLPActorConfig`; ``encoding``, ``critic``, ``credit_rule`` and
    ``explorer``: the configs of the situation encoding, the critic, the credit rule and the
    exploration; ``seed``: the Generator of the initial weights and of exploration.
    """

    ACTOR = MLPActor
    PARTS = dict(actor=MLPActorConfig, **ActorCritic.PARTS)
    mlp_ = learned_attribute('actor_', 'mlp_')

    def __init__(self, actor=MLPActorConfig(), encoding=SituationConfig(), critic=CriticConfig(),
                 credit_rule=CreditConfig(), explorer=ExplorationConfig(), seed=None):
        self._store_params(locals())
        self._check_params()
        self._init_state()
