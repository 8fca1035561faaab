"""The experiment registry: conditions as data, grouped by study, each one valid."""
import pytest

from uhlm_ros import learners
from uhlm_ros.experiments import cli, deep_rl
from uhlm_ros.experiments.registry import (check_condition, Condition, CONDITIONS,
                                           DEFAULT_STUDY, describe, GYM_LEARNERS, STUDIES)
from uhlm_ros.navigation.agent import RULE_BASES
from uhlm_ros.params import check_values, controller_params, CRITIC_PARAMS


def test_every_condition_validates_and_pins_its_rule_base():
    for name, cond in CONDITIONS.items():
        assert cond.name == name
        assert cond.study in STUDIES, name
        assert cond.rules in RULE_BASES, name
        assert cond.controller()['rules'] == cond.rules
        assert cond.label, name
        check_values(CRITIC_PARAMS, cond.critic)
        if cond.learner in GYM_LEARNERS:      # deep RL: its own table, through UHLMNav-v0
            deep_rl.split_params(cond.learner, cond.params)
            continue
        assert cond.learner in learners.names(), name
        check_values(controller_params(cond.learner), cond.controller())


def test_every_study_names_known_conditions_and_its_own_ones():
    for study in STUDIES.values():
        assert study.conditions and study.worlds, study.name
        assert set(study.conditions) <= set(CONDITIONS), study.name
        assert len(set(study.conditions)) == len(study.conditions)
        for a, b, metric, _ in study.pairs:
            assert a in study.conditions and b in study.conditions, (study.name, a, b)
            # a step-budget study compares its efficiency metrics (experiments.efficiency)
            assert metric in (('steps_to_90', 'success_final') if study.budget else
                              ('success', 'steps', 'path_ratio'))
    homes = {c.study for c in CONDITIONS.values()}
    assert homes == set(STUDIES)
    for cond in CONDITIONS.values():           # a condition runs in its own study
        assert cond.name in STUDIES[cond.study].conditions
    assert len(STUDIES[DEFAULT_STUDY].conditions) <= 8


@pytest.mark.parametrize('overrides,critic,needle', [
    ({'no_such_parameter': 1}, {}, "unknown parameter 'no_such_parameter'"),
    ({'iterations': 0}, {}, 'iterations'),
    ({}, {'step_kost': 1.0}, "unknown parameter 'step_kost'"),
    ({'rules': 'map'}, {}, 'the rule base goes in rules'),
])
def test_a_bad_condition_is_refused_in_one_line(overrides, critic, needle):
    with pytest.raises(ValueError) as err:
        Condition('bad', 'paper', 'mlp_art_rl', 'simple', 'a bad one', overrides, critic)
    text = str(err.value)
    assert '\n' not in text and text.startswith('condition bad') and needle in text


def test_unknown_learner_rule_base_are_refused():
    with pytest.raises(ValueError, match='unknown learner'):
        Condition('bad', 'paper', 'nope', 'simple', 'x')
    with pytest.raises(ValueError, match='rules must be one of'):
        Condition('bad', 'paper', 'rules', 'clever', 'x')
    check_condition(CONDITIONS['uhlm_memory'])       # a kept one passes again


def test_list_prints_every_study_and_condition(capsys):
    assert cli.main(['--list']) == 0
    out = capsys.readouterr().out
    assert out == describe() + '\n'
    for study in STUDIES:
        assert study in out
    for name in CONDITIONS:
        assert ('  %s ' % name) in out
    assert '%s (default)' % DEFAULT_STUDY in out


def test_study_runs_its_own_conditions_and_prints_an_estimate(tmp_path, capsys):
    out = str(tmp_path / 'nav')
    rc = cli.main(['--study', 'navigation', '--worlds', 'one_obstacle', '--seeds', '1',
                   '--episodes', '1', '--repeat', '0', '--workers', '1', '--out', out,
                   '--no-progress'])
    assert rc == 0
    printed = capsys.readouterr().out
    first = printed.splitlines()[0]
    assert first.startswith('navigation: 4 of 4 cells to compute, about ')
    report = open(str(tmp_path / 'nav' / 'report.md')).read()
    for name in STUDIES['navigation'].conditions:
        assert '| %s |' % name in report
    assert 'uhlm_memory' not in report
    # stored cells are not estimated again
    rc = cli.main(['--study', 'navigation', '--worlds', 'one_obstacle', '--seeds', '1',
                   '--episodes', '1', '--repeat', '0', '--workers', '1', '--out', out,
                   '--no-progress'])
    assert rc == 0 and 'navigation: 0 of 4 cells to compute' in capsys.readouterr().out


def test_unknown_study_or_condition_is_refused(capsys):
    with pytest.raises(SystemExit):
        cli.main(['--study', 'nope'])
    assert 'invalid choice' in capsys.readouterr().err
    assert cli.main(['--conditions', 'rules', '--out', '/nonexistent/x']) == 2
    err = capsys.readouterr().err
    assert 'unknown condition(s) rules' in err and len(err.strip().splitlines()) == 1
