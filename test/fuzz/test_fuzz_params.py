"""Fuzz the pure parameter checks: ``params.check_values`` with bad types and values.

Property: check_values raises ValueError (one line naming the parameter) or returns values each
of the default's type and passing its own check; the config builders then raise nothing but
ValueError; a valid call afterwards gives the defaults.
"""
from hypothesis import given
from hypothesis import strategies as st
import pytest

from sim_node.params import _same_type
from uhlm_ros.params import (agent_config, award_config, check_values,
                             controller_params, CRITIC_PARAMS, defaults)
from .fuzz_common import any_values, fuzz, hostile_floats

TABLES = {'controller': controller_params(), 'critic': CRITIC_PARAMS}


def _values(table):
    names = st.one_of(st.sampled_from([p.name for p in table]), st.text(max_size=12))
    extremes = st.one_of(hostile_floats(), st.integers(-2 ** 64, 2 ** 64),
                         st.lists(st.integers(-2 ** 40, 2 ** 40), max_size=4))
    return st.dictionaries(names, st.one_of(any_values(), extremes), max_size=6)


@fuzz
@pytest.mark.parametrize('table_name', sorted(TABLES))
@given(data=st.data())
def test_check_values(table_name, data):
    table = TABLES[table_name]
    values = data.draw(_values(table), label='values')
    try:
        merged = check_values(table, values)
    except ValueError as exc:
        message = str(exc)
        assert '\n' not in message and len(message) < 400, message
        assert any(name in message or repr(name) in message for name in values), message
    else:
        by_name = {p.name: p for p in table}
        for name, value in merged.items():
            spec = by_name[name]
            assert _same_type(spec.default, value), (name, value)
            assert spec.check(value) == '', (name, value)
        try:
            if table_name == 'controller':
                agent_config(merged)
            else:
                award_config(merged)
        except ValueError:
            pass                          # a check across parameters: a documented refusal
    assert check_values(table, {}) == defaults(table)
