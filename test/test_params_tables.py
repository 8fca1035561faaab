"""One source per parameter: every declared ROS parameter is a config dataclass field with the
same default and range, and every such field is declared."""
from dataclasses import fields, MISSING

import pytest

from sim_node.params import SIM_PARAMS, SimConfig
from uhlm_ros import learners
from uhlm_ros.gym.env import SIM_OPTIONS
from uhlm_ros.navigation.actions import TwistLimits
from uhlm_ros.navigation.agent import AgentConfig
from uhlm_ros.navigation.award import AwardConfig
from uhlm_ros.navigation.boundary import BoundaryConfig
from uhlm_ros.navigation.bug2 import Bug2Config
from uhlm_ros.navigation.episode_map import MapConfig
from uhlm_ros.navigation.features import FeatureConfig
from uhlm_ros.navigation.policy import PolicyConfig
from uhlm_ros.params import ALIASES, CRITIC_PARAMS, learner_params, RUNTIME_PARAMS

# (config dataclass, the prefix of its rows) of the controller's table
CONTROLLER_CONFIGS = ((AgentConfig, ''), (FeatureConfig, ''), (PolicyConfig, ''),
                      (BoundaryConfig, 'boundary.'), (MapConfig, 'map.'), (Bug2Config, 'bug2.'),
                      (TwistLimits, ''), (SimConfig, ''))
# the controller's own rows, read by the node alone (no config dataclass of the agent)
NODE_ONLY = {'learner', 'seed', 'model_file', 'save_period', 'award_timeout', 'startup_wait',
             'startup_step_readers', 'input_timeout'}
# the sim's rows the controller declares too: a turn is carried out as the sim limits it
FROM_SIM = {'max_angular', 'control_period'}


def _spec_fields(cls, prefix=''):
    """{row name: (default, min, max, choices)} of the spec() fields of ``cls``."""
    out = {}
    for f in fields(cls):
        meta = f.metadata.get('param')
        if meta is not None:
            assert f.default is not MISSING, (cls.__name__, f.name)
            out[prefix + f.name] = (f.default, meta['min'], meta['max'], meta['choices'])
    return out


def _rows(table):
    return {p.name: (p.default, p.min, p.max, p.choices) for p in table}


def test_every_controller_row_is_a_field_and_every_field_a_row():
    rows = _rows(RUNTIME_PARAMS)
    expected = {}
    for cls, prefix in CONTROLLER_CONFIGS:
        specs = _spec_fields(cls, prefix)
        if cls is SimConfig:
            specs = {k: v for k, v in specs.items() if k in FROM_SIM}
        expected.update(specs)
    own = {name: row for name, row in rows.items() if name not in NODE_ONLY}
    assert own == expected
    assert set(rows) - set(own) == NODE_ONLY
    assert len(rows) == len(RUNTIME_PARAMS)         # no row declared twice


def test_the_critic_the_sim_and_the_gym_read_their_config_dataclasses():
    assert _rows(CRITIC_PARAMS) == _spec_fields(AwardConfig)
    sim = _rows(SIM_PARAMS)
    assert {k: sim[k] for k in _spec_fields(SimConfig)} == _spec_fields(SimConfig)
    assert _rows(SIM_OPTIONS) == _spec_fields(SimConfig)      # the gym's world options


BUILTIN = [n for n in learners.names()
           if learners.get(n).__module__.startswith('uhlm_ros.learners.')]


@pytest.mark.parametrize('name', BUILTIN)
def test_every_learner_row_is_a_parameter_with_its_default(name):
    defaults = learners.get(name).param_defaults()
    docs = learners.parameters(name)
    rows = {p.name: p for p in learner_params(name)}
    assert set(rows) == set(docs) == set(defaults) - {'seed'}
    for pname, p in rows.items():
        default = defaults[pname]
        if isinstance(default, tuple):
            assert p.default == list(default), pname
        elif default is None:
            assert p.default == docs[pname][1].none_as, pname
        else:
            assert p.default == default, pname
        doc = docs[pname][1]
        if isinstance(p.default, (int, float)) and not isinstance(p.default, bool):
            assert (p.min, p.max) == (doc.min, doc.max), pname
        assert p.choices == doc.choices, pname


def test_each_alias_names_a_declared_row():
    rows = _rows(RUNTIME_PARAMS)
    for old, new in ALIASES.items():
        assert new in rows and old not in rows, (old, new)
