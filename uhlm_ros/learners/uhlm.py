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
import math

import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.base import (check_finite_award, Learner, N_INPUTS, N_OUTPUTS,
                                    ParamDoc)
from uhlm_ros.models import ART2, MLP, StepInfo
from uhlm_ros.models.common import check_vector, clip_coordinate
from uhlm_ros.models.mlp import _gaussian_phi, ebpp_phi

SITUATIONS = ('inputs', 'hidden', 'place')
BASELINES = ('value', 'other_side')
PLACE_WIDTH = 6          # situation='place': (dx, dy, wall cos, sin, goal cos, sin)
# situation='place' without a noted pose: the features' default target_distance_scale (m)
FALLBACK_DISTANCE_SCALE = 10.0
CREDITS = ('sign', 'scaled')
DECISIONS = ('all', 'hit', 'band')
VALUE_INITS = ('zero', 'first')
RETURNS = ('td', 'episode')
TRIAL_WHEN = ('always', 'bad')
# 'episode' returns: open transitions kept at most (the oldest is completed as it stands)
MAX_OPEN = 1000
# The alternatives a count-based trial may take per decision (the agent refuses BACK in the band
# and reads KEEP/BACK at a hit as the rule's own side).
_ALTERNATIVES = {'hit': (1, 2), 'band': (0, 1, 2)}

CRITIC_DOCS = {
    'situation': ParamDoc('What ART-2 clusters as a situation: the 15-vector inputs, the '
                          'MLP\'s hidden features, or the place (position relative to the '
                          'goal over place_scale, wall and goal directions; a departure from '
                          'the paper\'s inputs).', choices=SITUATIONS),
    'vigilance': ParamDoc('ART-2 radius R of a situation cluster (initial r when adaptive).',
                          min=0.0, max=10.0),
    'adaptive_vigilance': ParamDoc('Adapt r with the paper\'s rule (section III.B); false: '
                                   'a fixed radius.'),
    'max_clusters': ParamDoc('Cap on situation clusters (the nearest captures when full).',
                             min=1, max=100000),
    'gamma': ParamDoc('Discount per control step (semi-MDP: gamma^k over k steps).', min=0.0,
                      max=0.999999),
    'value_rate': ParamDoc('TD(0) learning rate of the cluster values V.', min=1e-6, max=1.0),
    'replay': ParamDoc('On an award-free step the cluster\'s stored award stands in.'),
    'semi_mdp': ParamDoc('Sum the rule steps\' awards into the transition (gamma^k '
                         'bootstrap); false: one-step TD between decisions.'),
    'credit': ParamDoc('Actor step size: sign (fixed rate, the paper) or scaled by '
                       'min(|delta|, 1).', choices=CREDITS),
    'exploration': ParamDoc('Initial exploration probability (random action) while '
                            'learning.', min=0.0, max=1.0),
    'exploration_decay': ParamDoc('Exploration factor per episode.', min=0.0, max=1.0),
    'exploration_min': ParamDoc('Floor of the exploration probability.', min=0.0, max=1.0),
    'decisions': ParamDoc('Which model-zone decisions the learner takes (the boundary rule '
                          'base): all, only the side at a hit point, or only early steering in '
                          'the band; the others stay the rule base\'s.', choices=DECISIONS),
    'rule_prior': ParamDoc('Margin added to the output of the rule base\'s own action before '
                           'the argmax: the learner follows the rule until its actor prefers '
                           'another action by more (0: off).', min=0.0, max=10.0),
    'try_alternatives': ParamDoc('Count-based exploration: at a recognised situation cluster '
                                 'where the rule\'s action was taken this many times (and no '
                                 'random exploration fired), take an alternative tried fewer '
                                 'times, once each (0: off).', min=0, max=100),
    'returns': ParamDoc('What a decision is credited with: td (the semi-MDP TD(0) target '
                        'R + gamma^k V(c\') at the next decision) or episode (the discounted '
                        'return to the end of the episode, Monte Carlo: every later award, '
                        'no bootstrap).', choices=RETURNS),
    'value_init': ParamDoc('V of a new cluster: zero, or its first return (then the actor is '
                           'not credited on that first transition: no baseline yet).',
                           choices=VALUE_INITS),
    'trial_when': ParamDoc('Where a count-based trial may happen: always (at every recognised '
                           'cluster) or bad (only at a cluster whose value V is below '
                           'bad_value: a situation whose outcomes were bad).',
                           choices=TRIAL_WHEN),
    'bad_value': ParamDoc('trial_when=bad: a cluster with V below this (award units) counts as '
                          'bad (the maze critic: below 0 = its returns mostly missed the goal).',
                          min=-1e6, max=1e6),
    'credit_margin': ParamDoc('The actor is credited (EBP or EBPP by the sign of the TD error) '
                              'only when |delta| exceeds this (award units; 0: every non-zero '
                              'delta, the paper\'s sign rule).', min=0.0, max=1e6),
    'trials_per_episode': ParamDoc('At most this many count-based trials per episode, so an '
                                   'episode\'s outcome can be told apart by the one choice '
                                   'that changed (0: no limit).', min=0, max=1000),
    'goal_weight': ParamDoc('Factor on the goal distance and bearing inputs (x[12], x[13]) in '
                            'the situation vector ART-2 clusters (situation=inputs only; the '
                            'actor sees the inputs unchanged; 1: as they are).', min=0.0,
                            max=100.0),
    'place_scale': ParamDoc('situation=place: the arena size (m) the position relative to the '
                            'goal is divided by (each coordinate then clipped to [-1, 1]).',
                            min=0.1, max=1000.0),
    'direction_weight': ParamDoc('situation=place: factor on the wall-direction and '
                                 'goal-direction unit vectors of the place vector.', min=0.0,
                                 max=100.0),
    'memory_choice': ParamDoc('At a recognised cluster where two or more of the decision\'s '
                              'actions were tried, take the one of the best mean return when '
                              'it leads the next by more than credit_margin (false: the actor '
                              'always).'),
    'baseline': ParamDoc('What the actor\'s credit compares a return with: value (the '
                         'cluster\'s V, the TD error) or other_side (the mean return of the '
                         'other side(s) tried at the same cluster; no credit before one was '
                         'tried).', choices=BASELINES),
}
ACTOR_DOCS = {
    'hidden': ParamDoc('Hidden layer sizes of the actor.', min=1),
    'rate': ParamDoc('EBP/EBPP learning rate r of the actor.', min=0.0, max=100.0),
    'iterations': ParamDoc('EBP/EBPP iterations per credited step (the paper: 1 or 5).', min=1,
                           max=100),
    'ebpp': ParamDoc('EBPP phi variant (see the models README).',
                     choices=('gaussian-signed', 'gaussian', 'reciprocal',
                              'reciprocal-clipped')),
    'k': ParamDoc('EBPP timidity k.', min=1e-9, max=100.0),
    'sigma': ParamDoc('EBPP sensitivity sigma (Gaussian variants).', min=1e-9, max=100.0),
    'target': ParamDoc('EBP target of the executed unit on a positive TD error.', min=0.5,
                       max=1.0),
    'jitter': ParamDoc('Size of the seeded jitter added to the initial weights 1/n.',
                       min=0.0, max=10.0),
    'init_gain': ParamDoc('Factor on the initial input-layer weights (1 + u) / n (1: the '
                          'paper\'s III.A step 1; larger: features that depend on the '
                          'inputs).',
                          min=1e-3, max=1000.0),
    'centre_inputs': ParamDoc('The actor sees 2x - 1 instead of x (features in [0, 1]).'),
    'train_hidden': ParamDoc('EBP/EBPP of the executed unit reaches the hidden layer too; '
                             'false: the output layer only (the other units stay as they '
                             'are).'),
}


class ActorCritic(Learner):
    """The critic, the credit rule and exploration; subclasses give the actor."""

    # the map memory's switch and sizes are the controller's (navigation.map_memory); a file
    # that holds them among this learner's parameters still loads
    _MOVED_PARAMS = ('map_memory', 'memory_radius', 'memory_max')

    def _check_params(self):
        if self.situation not in SITUATIONS:
            raise ValueError('situation must be one of %s' % ', '.join(SITUATIONS))
        if self.credit not in CREDITS:
            raise ValueError('credit must be one of %s' % ', '.join(CREDITS))
        for name in ('gamma', 'exploration', 'exploration_decay', 'exploration_min', 'value_rate'):
            v = float(getattr(self, name))
            if not 0.0 <= v <= 1.0:
                raise ValueError('%s must be in [0, 1], got %r' % (name, v))
        if not 0.0 <= float(self.vigilance):
            raise ValueError('vigilance must be >= 0')
        if self.decisions not in DECISIONS:
            raise ValueError('decisions must be one of %s' % ', '.join(DECISIONS))
        if self.returns not in RETURNS:
            raise ValueError('returns must be one of %s' % ', '.join(RETURNS))
        if self.value_init not in VALUE_INITS:
            raise ValueError('value_init must be one of %s' % ', '.join(VALUE_INITS))
        if not (math.isfinite(float(self.rule_prior)) and float(self.rule_prior) >= 0.0):
            raise ValueError('rule_prior must be finite and >= 0')
        if int(self.try_alternatives) < 0:
            raise ValueError('try_alternatives must be >= 0')
        if int(self.max_clusters) < 1:
            raise ValueError('max_clusters must be >= 1')
        if int(self.trials_per_episode) < 0:
            raise ValueError('trials_per_episode must be >= 0')
        if self.trial_when not in TRIAL_WHEN:
            raise ValueError('trial_when must be one of %s' % ', '.join(TRIAL_WHEN))
        if self.baseline not in BASELINES:
            raise ValueError('baseline must be one of %s' % ', '.join(BASELINES))
        if not (math.isfinite(float(self.place_scale)) and float(self.place_scale) > 0.0):
            raise ValueError('place_scale must be finite and > 0, got %r' % (self.place_scale,))
        for name, low in (('bad_value', -math.inf), ('credit_margin', 0.0),
                          ('goal_weight', 0.0), ('direction_weight', 0.0)):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= low):
                raise ValueError('%s must be finite%s, got %r'
                                 % (name, '' if low == -math.inf else ' and >= %g' % low, v))

    # -- fitted state --------------------------------------------------------------------------
    def _init_state(self):
        self.rng_ = np.random.default_rng(self.seed)
        self._init_actor()
        width = {'inputs': N_INPUTS, 'place': PLACE_WIDTH}.get(self.situation) or \
            self._hidden_width()
        self.art_ = ART2(width, vigilance=float(self.vigilance),
                         max_clusters=int(self.max_clusters))
        self.values_ = np.zeros(int(self.max_clusters))
        self.award_sums_ = np.zeros(int(self.max_clusters))
        self.award_counts_ = np.zeros(int(self.max_clusters), dtype=np.int64)
        self.visits_ = np.zeros(int(self.max_clusters), dtype=np.int64)   # completed transitions
        self.tries_ = np.zeros((int(self.max_clusters), N_OUTPUTS), dtype=np.int64)
        # the mean return per cluster and executed action (baseline='other_side')
        self.side_sums_ = np.zeros((int(self.max_clusters), N_OUTPUTS))
        self.side_counts_ = np.zeros((int(self.max_clusters), N_OUTPUTS), dtype=np.int64)
        self._place = None          # (pose, goal) from the agent's note_place
        self._last_kind = None      # the decision kind of the last predict
        self._last_place = None     # (x, place vector) of the last predict
        self._decision = None       # (kind, rule's action) from the agent's note_decision
        self._trialled = None       # (cluster, action) of the count-based trial just asked
        self._trials_now = 0        # count-based trials in this episode
        self.r_ = float(self.vigilance)
        self.last_created_sign_ = 0
        self.episodes_ = 0
        self.explore = True
        self._pending = None        # [x, action, cluster, discounted award sum, k, actor memo]
        self._open = []             # returns='episode': the episode's transitions, in order
        self._near = None           # (x, nearest cluster, distance) of the last predict

    @property
    def n_clusters(self):
        return self.art_.n_clusters_

    @property
    def vigilance_(self):
        return self.r_

    def exploration_now(self):
        """The exploration probability of the current episode."""
        return max(float(self.exploration_min),
                   float(self.exploration) * float(self.exploration_decay) ** self.episodes_)

    # -- the critic ----------------------------------------------------------------------------
    def _situation(self, x, memo, place=None):
        if self.situation == 'place':
            return self._place_of(x, place)
        if self.situation != 'inputs':
            return self._hidden_of(x, memo)
        if float(self.goal_weight) == 1.0:
            return x
        s = np.array(x, dtype=float)
        s[12:14] *= float(self.goal_weight)     # goal distance and bearing
        return s

    def _place_of(self, x, place):
        """situation='place': the place vector of the decision at x. ``place`` is the
        (pose, goal) the agent noted for this predict; learn() of the same x reuses it."""
        if place is not None:
            s = place_vector(x, place[0], place[1], float(self.place_scale),
                             float(self.direction_weight))
            if s is not None:
                self._last_place = (np.array(x, dtype=float), s)
                return s
        last = self._last_place
        if last is not None and _same(last[0], x):
            return last[1]
        return place_from_features(x, float(self.place_scale), float(self.direction_weight))

    def note_place(self, pose, goal):
        """The agent's pose (x, y, yaw) and goal (x, y) of the decision ``predict`` comes next
        (situation='place'; a learner of another situation ignores it)."""
        self._place = (pose, goal) if self.situation == 'place' else None

    def _value(self, s, x=None):
        c, d = self.art_._nearest(s)
        self._near = (x, c, d)            # the same x reaches learn() next: no second search
        return 0.0 if c < 0 else float(self.values_[c])

    def _cluster(self, s, award, x=None):
        """ART-2 for situation s of a step with ``award``: (cluster, created)."""
        art = self.art_
        near, self._near = self._near, None
        if near is not None and near[0] is not None and x is not None and \
                self.situation == 'inputs' and _same(near[0], x):
            c, d = near[1], near[2]
        else:
            c, d = art._nearest(s)
        sign = 1 if award > 0 else (-1 if award < 0 else 0)
        created = False
        if d > self.r_:
            if self.adaptive_vigilance and c >= 0 and (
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

    # -- operation -----------------------------------------------------------------------------
    def note_decision(self, kind, default):
        """The agent's hint before ``predict``: which decision (``'hit'``, ``'band'``) and the
        rule base's own action for it."""
        self._decision = (str(kind), int(default))

    def predict(self, x):
        x = check_vector('x', x, N_INPUTS)
        kind, default = self._decision or (None, None)
        place, self._place = self._place, None
        self._decision = None
        self._trialled = None
        if kind is not None and self.decisions != 'all' and kind != self.decisions:
            return None      # not this learner's decision: a rule step (its award is summed)
        self._last_kind = kind
        y, memo = self._act(x)
        value = self._value(self._situation(x, memo, place), x)
        if self._pending is not None:
            self._complete(value)
        out = np.array(y, dtype=float)
        if kind in _ALTERNATIVES and self.decisions != 'all':
            # a learner of one decision: only the actions the agent carries out as it compete
            # (at a hit the two sides; KEEP or BACK would hand the choice back unlearned)
            low = float(out.min()) - 1.0
            for a in range(N_OUTPUTS):
                if a not in _ALTERNATIVES[kind]:
                    out[a] = low
        if default is not None and 0 <= default < N_OUTPUTS:
            out[default] += float(self.rule_prior)
        if self.memory_choice and kind in _ALTERNATIVES:
            a = self._memory_choice(kind)
            if a is not None:
                out[a] = float(out.max()) + 1e-3
        if self.explore and self.rng_.random() < self.exploration_now():
            a = int(self.rng_.integers(N_OUTPUTS))
            out[a] = float(out.max()) + 1e-3     # the explored action is the argmax
        elif self.explore and int(self.try_alternatives) > 0 and default is not None:
            a = self._trial(kind, default)
            if a is not None:
                out[a] = float(out.max()) + 1e-3
        return out

    def _memory_choice(self, kind):
        """memory_choice: the action of the best mean return at the recognised cluster, when it
        leads the next tried one by more than credit_margin; else None."""
        _, c, d = self._near if self._near is not None else (None, -1, math.inf)
        if c < 0 or d > self.r_:
            return None
        means = self._side_means(c, _ALTERNATIVES[kind])
        if len(means) < 2:
            return None
        means.sort(reverse=True)
        if means[0][0] - means[1][0] > float(self.credit_margin):
            return means[0][1]
        return None

    def _trial(self, kind, default):
        """Count-based exploration at a recognised cluster: an alternative tried fewer times
        than the rule's action once the rule's action was taken ``try_alternatives`` times."""
        _, c, d = self._near if self._near is not None else (None, -1, math.inf)
        if c < 0 or d > self.r_:
            return None                   # a new situation: the rule (or the actor) first
        tries = self.tries_[c]
        if tries[default] < int(self.try_alternatives):
            return None
        options = [a for a in _ALTERNATIVES.get(kind, (0, 1, 2)) if a != default and
                   tries[a] < 1]
        if not options:
            return None
        if self.trial_when == 'bad' and self.values_[c] >= float(self.bad_value):
            return None          # the rule's outcomes here were good enough: nothing to try
        if 0 < int(self.trials_per_episode) <= self._trials_now:
            return None          # one change per episode: its outcome is the trial's
        self._trials_now += 1
        a = options[0]
        tries[a] += 1          # counted when asked: a choice the agent refuses is not retried
        self._trialled = (c, a)
        return a

    def learn(self, x, award, y=None):
        award = check_finite_award(award)
        x = check_vector('x', x, N_INPUTS)
        if self._pending is not None:          # two judged steps with no decision between
            self._complete(None)
        self._add_to_open(award)
        memo = self._memo(x)
        if y is None:
            y = self._act(x, commit=False)[0]
        a = int(np.argmax(y))
        c, created = self._cluster(self._situation(x, memo), award, x)
        if c >= 0:
            if self._trialled != (c, a):     # a trial was counted when it was asked
                self.tries_[c, a] += 1
            self.award_sums_[c] += award
            self.award_counts_[c] += 1
            if award == 0 and self.replay and self.award_counts_[c] > 1:
                award = float(self.award_sums_[c] / self.award_counts_[c])
        if self.returns == 'episode':
            self._open.append([x, a, c, award, 1, memo, self._last_kind])
            if len(self._open) > MAX_OPEN:
                self._pending = self._open.pop(0)
                self._complete(None)
        else:
            self._pending = [x, a, c, award, 1, memo, self._last_kind]
        return StepInfo(branch='created' if created else 'recognized', created=created,
                        cluster=c, cluster_award=int(np.sign(award)), action=a,
                        vigilance=self.r_,
                        value=float(self.values_[c]) if c >= 0 else math.nan)

    def award_only(self, award):
        if self._pending is not None and self.semi_mdp:
            p = self._pending
            p[3] += float(self.gamma) ** p[4] * check_finite_award(award)
            p[4] += 1
        if self.semi_mdp:
            self._add_to_open(check_finite_award(award))

    def _add_to_open(self, award):
        """returns='episode': a later step's award enters every open transition's return."""
        for p in self._open:
            p[3] += float(self.gamma) ** p[4] * award
            p[4] += 1

    def end_episode(self):
        if self._pending is not None:
            self._complete(None)
        for p in self._open:                   # Monte Carlo returns, in time order
            self._pending = p
            self._complete(None)
        self._open = []
        self._trials_now = 0
        self.episodes_ += 1
        self._end_actor_episode()

    def _complete(self, next_value):
        """delta = R + gamma^k V(c') - V(c); V(c) += beta delta; credit the executed unit."""
        x, a, c, ret, k, memo, kind = self._pending
        self._pending = None
        if c < 0:
            return math.nan
        boot = 0.0 if next_value is None else float(self.gamma) ** k * next_value
        g = ret + boot
        other = self._other_side_return(c, a, kind) if self.baseline == 'other_side' else None
        self.side_sums_[c, a] += g
        self.side_counts_[c, a] += 1
        first = self.visits_[c] == 0
        self.visits_[c] += 1
        if first and self.value_init == 'first':
            # no baseline yet: V(c) starts at the first return, the actor is not credited
            self.values_[c] = g
            self.last_td_ = 0.0
            return 0.0
        delta = g - self.values_[c]
        self.values_[c] += float(self.value_rate) * delta
        if self.baseline == 'other_side':
            # the executed side against the other side(s) tried here, not against V
            credit = 0.0 if other is None else g - other
        else:
            credit = delta
        scale = 1.0 if self.credit == 'sign' else min(abs(credit), 1.0)
        if abs(credit) <= float(self.credit_margin):
            pass               # within the margin: noise, the actor is not credited
        elif credit > 0.0:
            self._attract(x, a, scale, memo)
        elif credit < 0.0:
            self._repel(x, a, scale, memo)
        self.last_td_ = float(delta)
        return float(delta)

    def _other_side_return(self, c, a, kind):
        """The best mean return of the other actions of this decision tried at cluster c (None:
        none was tried)."""
        means = self._side_means(c, [b for b in _ALTERNATIVES.get(kind, range(N_OUTPUTS))
                                     if b != a])
        return max(m for m, _ in means) if means else None

    def _side_means(self, c, actions):
        """(mean return, action) at cluster c for each of ``actions`` tried there."""
        return [(float(self.side_sums_[c, b] / self.side_counts_[c, b]), b)
                for b in actions if self.side_counts_[c, b] > 0]

    # -- persistence ---------------------------------------------------------------------------
    def _get_state(self):
        state = {'art.' + k: v for k, v in self.art_._get_state().items()}
        state.update(values=self.values_, award_sums=self.award_sums_,
                     award_counts=self.award_counts_, visits=self.visits_, tries=self.tries_,
                     side_sums=self.side_sums_, side_counts=self.side_counts_,
                     r=np.array(self.r_),
                     episodes=np.array(self.episodes_))
        state.update({'actor.' + k: v for k, v in self._actor_state().items()})
        return state

    def _set_state(self, state):
        self.art_._set_state({k[4:]: v for k, v in state.items() if k.startswith('art.')})
        for name in ('values', 'award_sums', 'award_counts', 'visits', 'tries', 'side_sums',
                     'side_counts'):
            if name not in state and name in ('visits', 'tries', 'side_sums', 'side_counts'):
                continue           # a file from before these counts: they start at zero
            arr = np.asarray(state[name])
            if arr.shape != getattr(self, name + '_').shape:
                raise ValueError('%s has shape %s' % (name, arr.shape))
            setattr(self, name + '_', arr.copy())
        self.r_ = float(state['r'])
        self.episodes_ = int(state['episodes'])
        self._near = None
        self._last_place = None
        self._set_actor_state({k[6:]: v for k, v in state.items() if k.startswith('actor.')})

    # -- the actor (subclasses) ----------------------------------------------------------------
    def _end_actor_episode(self):
        pass


@register('uhlm', 'MLP-ART-RL as an actor-critic: ART-2 situations with TD values, the TD '
          'error\'s sign chooses EBP or EBPP of the executed unit')
class UHLM(ActorCritic):
    """MLP actor + ART-2 situation critic (module docstring)."""

    PARAMS = dict(ACTOR_DOCS, **CRITIC_DOCS)

    def __init__(self, hidden=(10,), rate=2.0, iterations=1, ebpp='gaussian-signed', k=0.2,
                 sigma=0.2, target=1.0, jitter=2.0, init_gain=3.0, centre_inputs=True,
                 train_hidden=True,
                 situation='inputs', vigilance=0.3,
                 adaptive_vigilance=False, max_clusters=100, gamma=0.9, value_rate=0.3,
                 replay=True, semi_mdp=True, credit='sign', exploration=0.2,
                 exploration_decay=0.85, exploration_min=0.0, decisions='all', rule_prior=0.0,
                 try_alternatives=0, value_init='zero', returns='td', trial_when='always',
                 bad_value=0.0, credit_margin=0.0, trials_per_episode=0, goal_weight=1.0,
                 place_scale=12.0, direction_weight=0.5, baseline='value',
                 memory_choice=False, seed=None):
        self._store_params(locals())
        self._check_params()
        self._init_state()

    def _init_actor(self):
        self.mlp_ = MLP(N_INPUTS, N_OUTPUTS, hidden=tuple(self.hidden), rate=self.rate,
                        iterations=self.iterations, jitter=self.jitter, ebpp_variant=self.ebpp,
                        k=self.k, sigma=self.sigma, seed=self.rng_)
        self.mlp_.weights_[0] *= float(self.init_gain)     # the input layer only

    def _hidden_width(self):
        return int(tuple(self.hidden)[-1])

    def _memo(self, x):
        return None

    def _in(self, x):
        # centred inputs 2x - 1 (features are in [0, 1]); the paper feeds x as it is
        return 2.0 * x - 1.0 if self.centre_inputs else x

    def _act(self, x, commit=True):
        return self.mlp_._forward(self._in(x))[-1], None

    def _hidden_of(self, x, memo):
        return self.mlp_._forward(self._in(x))[-2]

    def _attract(self, x, a, scale, memo):
        mlp = self.mlp_
        for _ in range(int(self.iterations)):
            acts = mlp._forward(self._in(x))
            y = acts[-1]
            # III.B EBP on the executed unit only: phi_a = y_a (1 - y_a) (d_a - y_a)
            phi = np.zeros(N_OUTPUTS)
            phi[a] = y[a] * (1.0 - y[a]) * (float(self.target) - y[a])
            self._apply(acts, phi, mlp.rate * scale)

    def _repel(self, x, a, scale, memo):
        mlp = self.mlp_
        for _ in range(int(self.iterations)):
            acts = mlp._forward(self._in(x))
            y = acts[-1]
            # III.B EBPP (a = -1) away from the danger vector d = y, on the executed unit only
            phi = np.zeros(N_OUTPUTS)
            phi[a] = _repel_phi(y[a], self.ebpp, self.k, self.sigma)
            self._apply(acts, phi, -mlp.rate * scale)

    def _apply(self, acts, phi, scale):
        if self.train_hidden:
            self.mlp_._backward(acts, phi, scale)
            return
        # output layer only: the other units' weights and the shared features stay as they are
        sphi = phi * scale
        self.mlp_.weights_[-1] += np.multiply.outer(acts[-2], sphi)
        self.mlp_.biases_[-1] += sphi

    def _actor_state(self):
        return self.mlp_._get_state()

    def _set_actor_state(self, state):
        self.mlp_._set_state(state)


def _same(a, b):
    """a == b for two checked 1-D vectors (the hot path's cheaper np.array_equal)."""
    return a is b or (a.shape == b.shape and bool((a == b).all()))


def _repel_phi(y, variant, k, sigma):
    """EBPP phi of one output at its own value (d = y): every variant gives k y (1 - y) or k."""
    ya = np.array([y])
    if variant in ('gaussian', 'gaussian-signed'):
        return float(_gaussian_phi(ya, ya.copy(), k, sigma, variant == 'gaussian-signed')[0])
    return float(ebpp_phi(ya, ya.copy(), variant, k, sigma)[0])


def _unit(angle, weight):
    return weight * math.cos(angle), weight * math.sin(angle)


def _place(dx, dy, yaw, goal_dir, x, scale, weight):
    """(dx / L, dy / L) clipped to [-1, 1], the wall's and the goal's odom-frame directions."""
    # the wall: the nearest of the 12 sectors (sector j at body angle -pi + j pi / 6)
    j = int(np.argmin(np.asarray(x[:12], dtype=float)))
    wall = yaw - math.pi + j * math.pi / 6.0
    return np.array([min(max(dx / scale, -1.0), 1.0), min(max(dy / scale, -1.0), 1.0),
                     *_unit(wall, weight), *_unit(goal_dir, weight)])


def place_vector(x, pose, goal, scale, weight):
    """situation='place' from the pose (x, y, yaw) and goal (x, y): the position relative to the
    goal over ``scale`` (clipped to [-1, 1]), the wall's and the goal's direction in the odom
    frame as unit vectors times ``weight``. None for a pose or goal that is not finite (or not
    numbers): the caller falls back to :func:`place_from_features`."""
    try:
        px, py, yaw = (float(v) for v in tuple(pose)[:3])
        gx, gy = (float(v) for v in tuple(goal)[:2])
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in (px, py, yaw, gx, gy)):
        return None
    # positions clipped as the features clip them, so the difference stays finite
    px, py, gx, gy = (clip_coordinate(v) for v in (px, py, gx, gy))
    dx, dy = px - gx, py - gy
    return _place(dx, dy, yaw, math.atan2(-dy, -dx), x, scale, weight)


def place_from_features(x, scale, weight):
    """situation='place' rebuilt from the 15-vector alone (no pose noted): distance x[12] times
    the features' default scale (10 m, so clipped beyond), relative bearing x[13] (the default
    target_direction) and yaw x[14]."""
    yaw = float(x[14]) * 2.0 * math.pi - math.pi
    goal_dir = yaw + float(x[13]) * 2.0 * math.pi - math.pi
    d = float(x[12]) * FALLBACK_DISTANCE_SCALE
    return _place(-d * math.cos(goal_dir), -d * math.sin(goal_dir), yaw, goal_dir, x, scale,
                  weight)
