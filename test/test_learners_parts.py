"""Learners by composition: each part's config checks its fields, constructors stay small, and
the parameters stay flat through get_params/set_params/make/save/load (old files included)."""
import dataclasses
import inspect
import json

import numpy as np
import pytest

from sim_node.params import spec
from uhlm_ros import learners
from uhlm_ros.learners.base import Learner, spec_names
from uhlm_ros.learners.credit import CreditConfig
from uhlm_ros.learners.critic import CriticConfig
from uhlm_ros.learners.exploration import ExplorationConfig
from uhlm_ros.learners.rnn_rl import ElmanActorConfig, RNNRL
from uhlm_ros.learners.situation import SituationConfig
from uhlm_ros.learners.uhlm import MLPActorConfig, UHLM
from uhlm_ros.params import learner_params

CONFIGS = (SituationConfig, CriticConfig, CreditConfig, ExplorationConfig, MLPActorConfig,
           ElmanActorConfig)
# One bad value per field that has a check, with the words of the refusal.
BAD = {
    SituationConfig: [(dict(situation='where'), 'situation must be one of'),
                      (dict(place_scale=0.0), 'place_scale must be finite and > 0'),
                      (dict(place_scale=float('inf')), 'place_scale must be finite'),
                      (dict(goal_weight=-1.0), 'goal_weight must be finite and >= 0'),
                      (dict(direction_weight=float('nan')), 'direction_weight must be finite')],
    CriticConfig: [(dict(vigilance=-0.1), 'vigilance must be >= 0'),
                   (dict(max_clusters=0), 'max_clusters must be >= 1'),
                   (dict(gamma=1.5), r'gamma must be in \[0, 1\]'),
                   (dict(value_rate=-0.1), r'value_rate must be in \[0, 1\]'),
                   (dict(returns='later'), 'returns must be one of'),
                   (dict(value_init='one'), 'value_init must be one of')],
    CreditConfig: [(dict(credit='some'), 'credit must be one of'),
                   (dict(baseline='median'), 'baseline must be one of'),
                   (dict(credit_margin=-1.0), 'credit_margin must be finite and >= 0')],
    ExplorationConfig: [(dict(exploration=1.2), r'exploration must be in \[0, 1\]'),
                        (dict(exploration_decay=-1.0), r'exploration_decay must be in'),
                        (dict(exploration_min=2.0), r'exploration_min must be in'),
                        (dict(decisions='some'), 'decisions must be one of'),
                        (dict(rule_prior=-1.0), 'rule_prior must be finite and >= 0'),
                        (dict(try_alternatives=-1), 'try_alternatives must be >= 0'),
                        (dict(trial_when='never'), 'trial_when must be one of'),
                        (dict(bad_value=float('inf')), 'bad_value must be finite'),
                        (dict(trials_per_episode=-1), 'trials_per_episode must be >= 0')],
    MLPActorConfig: [(dict(hidden=(0,)), 'hidden layer width must be >= 1'),
                     (dict(rate=-1.0), 'rate must be >= 0'),
                     (dict(iterations=0), 'iterations must be >= 1'),
                     (dict(ebpp='soft'), 'ebpp must be one of'),
                     (dict(k=0.0), 'k must be > 0'),
                     (dict(sigma=-1.0), 'sigma must be > 0'),
                     (dict(jitter=-1.0), 'jitter must be >= 0'),
                     (dict(init_gain=0.0), 'init_gain must be > 0')],
    ElmanActorConfig: [(dict(n_hidden=0), 'n_hidden, bptt and iterations must be >= 1'),
                       (dict(bptt=0), 'n_hidden, bptt and iterations must be >= 1'),
                       (dict(iterations=0), 'n_hidden, bptt and iterations must be >= 1'),
                       (dict(ebpp='soft'), 'ebpp must be one of'),
                       (dict(rate=float('nan')), 'rate must be finite')],
}


# ------------------------------------------------------------------ the parts' configs
@pytest.mark.parametrize('config', CONFIGS, ids=lambda c: c.__name__)
def test_each_part_config_refuses_a_bad_field_in_one_line(config):
    config()                                   # the defaults are fine
    for bad, words in BAD[config]:
        with pytest.raises(ValueError, match=words):
            config(**bad)
        with pytest.raises(ValueError, match=words):     # and so does a changed copy
            dataclasses.replace(config(), **bad)


@pytest.mark.parametrize('config', CONFIGS, ids=lambda c: c.__name__)
def test_each_part_config_is_frozen_and_every_field_is_a_described_parameter(config):
    c = config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.__setattr__(dataclasses.fields(c)[0].name, None)
    names = [f.name for f in dataclasses.fields(config)]
    assert list(spec_names(config)) == names
    for f in dataclasses.fields(config):
        assert f.metadata['param']['description'].strip(), (config.__name__, f.name)


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_the_ros_rows_are_the_part_fields(name):
    """Every declared parameter is a field of one part (or the learner's own), with its default
    and range, and the reverse."""
    cls = learners.get(name)
    rows = {p.name: p for p in learner_params(name)}
    fields = {}
    for part, config in cls.PARTS.items():
        default = cls._part_default(part)
        for f in dataclasses.fields(config):
            fields[f.name] = (getattr(default, f.name), f.metadata['param'])
    assert set(rows) == set(fields)
    for pname, (default, meta) in fields.items():
        row = rows[pname]
        assert row.description == meta['description']
        assert row.choices == meta['choices']
        if isinstance(default, tuple):
            assert row.default == list(default)
        else:
            assert row.default == default and type(row.default) is type(default)
            if not isinstance(default, (bool, str)):
                assert (row.min, row.max) == (meta['min'], meta['max'])
        assert row.check(row.default) == ''


# ------------------------------------------------------------------ small constructors
@pytest.mark.parametrize('cls', [UHLM, RNNRL])
def test_the_actor_critic_constructors_take_at_most_15_arguments(cls):
    args = [p for p in inspect.signature(cls.__init__).parameters if p != 'self']
    assert len(args) <= 15
    assert set(cls.PARTS) <= set(args)
    lr = cls(critic=CriticConfig(gamma=0.5), explorer=ExplorationConfig(exploration=0.0),
             seed=3)
    assert lr.get_params()['gamma'] == 0.5 and lr.get_params()['exploration'] == 0.0


def test_the_part_default_differs_per_learner():
    assert learners.get('uhlm').param_defaults()['gamma'] == 0.9
    assert learners.get('rnn_rl').param_defaults()['gamma'] == 0.7
    assert learners.make('rnn_rl', rate=0.25).get_params()['gamma'] == 0.7


def test_a_part_argument_of_the_wrong_type_is_refused():
    with pytest.raises(TypeError, match='critic must be a CriticConfig'):
        UHLM(critic=CreditConfig())


def test_a_flat_name_declared_twice_is_refused_when_the_class_is_defined():
    @dataclasses.dataclass(frozen=True)
    class Part:
        gamma: float = spec(0.5, 'A discount.')

    with pytest.raises(TypeError, match='gamma is declared twice'):
        class Clash(Learner):
            PARTS = {'part': Part}

            def __init__(self, part=Part(), gamma=0.9):
                pass

    with pytest.raises(TypeError, match='critic is declared twice'):
        @dataclasses.dataclass(frozen=True)
        class Named:
            critic: float = spec(0.5, 'A field named like a part.')

        class Clash2(Learner):
            PARTS = {'critic': CriticConfig, 'other': Named}

            def __init__(self, critic=CriticConfig(), other=Named()):
                pass

    with pytest.raises(TypeError, match='not a constructor argument'):
        class Missing(Learner):
            PARTS = {'critic': CriticConfig}

            def __init__(self, seed=None):
                pass


# ------------------------------------------------------------------ flat parameters
FLAT = dict(gamma=0.95, situation='place', vigilance=0.2, credit='scaled', credit_margin=2.0,
            decisions='hit', rule_prior=0.3, try_alternatives=1, returns='episode',
            value_init='first', baseline='other_side', memory_choice=True, iterations=2,
            exploration=0.1, target=0.95)


@pytest.mark.parametrize('name,actor', [('uhlm', dict(hidden=(6,), init_gain=2.0)),
                                        ('rnn_rl', dict(n_hidden=5, bptt=2))])
def test_flat_names_round_trip_through_get_set_save_load(tmp_path, name, actor):
    flat = dict(FLAT, **actor)
    lr = learners.make(name, seed=4, **flat)
    p = lr.get_params()
    assert {k: p[k] for k in flat} == flat and p['seed'] == 4
    assert list(p) == list(learners.get(name).param_defaults())   # flat, one order
    assert lr.critic.gamma == 0.95 and lr.encoding.situation == 'place'
    assert lr.credit_rule.baseline == 'other_side' and lr.explorer.decisions == 'hit'
    # set_params: a field changes alone, the other fields of its part stay
    lr.set_params(gamma=0.5, rule_prior=0.1)
    assert lr.critic.gamma == 0.5 and lr.critic.vigilance == 0.2
    assert lr.explorer.rule_prior == 0.1 and lr.explorer.decisions == 'hit'
    assert lr.critic_.config is lr.critic and lr.explorer_.config is lr.explorer
    with pytest.raises(ValueError, match=r'gamma must be in \[0, 1\]'):
        lr.set_params(gamma=2.0, rule_prior=0.2)
    assert lr.critic.gamma == 0.5 and lr.explorer.rule_prior == 0.1   # nothing half-changed
    with pytest.raises(ValueError, match='takes no parameter'):
        lr.set_params(hiddenn=3)
    lr.set_params(**lr.get_params())
    assert lr.get_params() == dict(p, gamma=0.5, rule_prior=0.1)
    # learn a little, save, load: the same flat parameters and learned state
    rng = np.random.default_rng(0)
    for i in range(30):
        x = rng.random(15)
        lr.note_decision('hit', 1)
        lr.note_place((float(i), 1.0, 0.0), (5.0, 5.0))
        y = lr.predict(x)
        if y is not None:
            lr.learn(x, float(rng.choice([-1.0, 0.0, 1.0])), y)
        if i % 10 == 9:
            lr.end_episode()
    path = tmp_path / 'l.npz'
    lr.save(path)
    with np.load(path) as z:
        saved = json.loads(str(z['__params__']))
    # the file's parameters are flat: one JSON object of the flat names (lists for tuples)
    assert {k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()} == \
        lr.get_params()
    back = learners.load(path)
    assert type(back) is type(lr) and back.get_params() == lr.get_params()
    a, b = lr._get_state(), back._get_state()
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_semi_mdp_of_the_critic_part_decides_whether_rule_awards_are_awaited():
    assert learners.make('uhlm').wants_rule_awards
    assert not learners.make('uhlm', semi_mdp=False).wants_rule_awards
    assert not learners.make('qlearning', semi_mdp=False).wants_rule_awards
    assert learners.make('td_falcon').wants_rule_awards


# Flat __params__ as the learner wrote them before it was built from parts (one constructor of
# 38 / 36 keyword arguments, in that order), map memory names included.
OLD_UHLM = dict(
    hidden=[6], rate=2.0, iterations=5, ebpp='gaussian-signed', k=0.2, sigma=0.2, target=1.0,
    jitter=2.0, init_gain=3.0, centre_inputs=True, train_hidden=True, situation='place',
    vigilance=0.15, adaptive_vigilance=False, max_clusters=50, gamma=0.999, value_rate=0.3,
    replay=False, semi_mdp=True, credit='sign', exploration=0.0, exploration_decay=0.85,
    exploration_min=0.0, decisions='hit', rule_prior=0.3, try_alternatives=1,
    value_init='first', returns='episode', trial_when='bad', bad_value=0.0, credit_margin=40.0,
    trials_per_episode=0, goal_weight=3.0, place_scale=12.0, direction_weight=0.5,
    baseline='other_side', memory_choice=True, seed=7, map_memory=True, memory_radius=0.1,
    memory_max=20000)
OLD_RNN = dict(
    n_hidden=4, bptt=2, rate=0.5, iterations=1, ebpp='gaussian', k=1.0, sigma=0.2, target=0.9,
    jitter=0.5, situation='inputs', vigilance=0.3, adaptive_vigilance=True, max_clusters=20,
    gamma=0.7, value_rate=0.3, replay=True, semi_mdp=False, credit='scaled', exploration=0.2,
    exploration_decay=0.85, exploration_min=0.0, decisions='all', rule_prior=0.0,
    try_alternatives=0, value_init='zero', returns='td', trial_when='always', bad_value=0.0,
    credit_margin=0.0, trials_per_episode=0, goal_weight=1.0, place_scale=12.0,
    direction_weight=0.5, baseline='value', memory_choice=False, seed=None)


def _old_arrays(name, params, n_clusters, width, actor):
    rng = np.random.default_rng(1)
    arrays = {
        '__format__': np.array('uhlm_ros.learner'), '__version__': np.array(1),
        '__learner__': np.array(name), '__params__': np.array(json.dumps(params)),
        '__rng__': np.array(''),
        'learned.art.centers': rng.random((2, width)),
        'learned.art.counts': np.array([3, 1], dtype=np.int64),
        'learned.values': np.r_[0.5, -1.0, np.zeros(n_clusters - 2)],
        'learned.award_sums': np.r_[2.0, -1.0, np.zeros(n_clusters - 2)],
        'learned.award_counts': np.r_[3, 1, np.zeros(n_clusters - 2)].astype(np.int64),
        'learned.r': np.array(0.3), 'learned.episodes': np.array(4),
    }
    arrays.update({'learned.actor.' + k: v for k, v in actor.items()})
    return arrays


def test_a_flat_params_file_from_before_the_parts_loads(tmp_path):
    fresh = learners.make('uhlm', hidden=(6,), seed=0)
    actor = {k[len('actor.'):]: v for k, v in fresh._get_state().items()
             if k.startswith('actor.')}
    path = tmp_path / 'old_uhlm.npz'
    arrays = _old_arrays('uhlm', OLD_UHLM, 50, 6, actor)
    arrays['learned.tries'] = np.ones((50, 4), dtype=np.int64)      # no visits / side_*
    np.savez(path, **arrays)
    lr = learners.load(path)
    assert isinstance(lr, UHLM)
    want = {k: v for k, v in OLD_UHLM.items()
            if k not in ('map_memory', 'memory_radius', 'memory_max')}
    want['hidden'] = (6,)
    assert lr.get_params() == want
    assert lr.critic == CriticConfig(vigilance=0.15, max_clusters=50, gamma=0.999,
                                     replay=False, value_init='first', returns='episode')
    assert lr.actor.iterations == 5 and lr.encoding.situation == 'place'
    assert lr.n_clusters == 2 and lr.episodes_ == 4 and lr.vigilance_ == 0.3
    np.testing.assert_array_equal(lr.values_[:2], [0.5, -1.0])
    assert lr.tries_.sum() == 200 and lr.visits_.sum() == 0 and lr.side_counts_.sum() == 0
    for w, saved in zip(lr.mlp_.weights_, fresh.mlp_.weights_):
        np.testing.assert_array_equal(w, saved)

    h = 4
    actor = dict(w_in=np.full((15, h), 0.1), w_ctx=np.full((h, h), 0.2), b_h=np.zeros(h),
                 w_out=np.full((h, 4), 0.3), b_out=np.zeros(4))
    path = tmp_path / 'old_rnn.npz'
    np.savez(path, **_old_arrays('rnn_rl', OLD_RNN, 20, 15, actor))
    lr = learners.load(path)
    assert isinstance(lr, RNNRL) and lr.get_params() == OLD_RNN
    assert lr.actor == ElmanActorConfig(n_hidden=4, bptt=2, ebpp='gaussian')
    assert not lr.wants_rule_awards                      # semi_mdp False, through the part
    np.testing.assert_array_equal(lr.actor_.w_ctx_, actor['w_ctx'])
    assert lr.predict(np.full(15, 0.5)).shape == (4,)
