"""World files in uhlm-experiments, the held-out list, and the literal rules reproduced."""
import json
import os

import pytest

from sim_node.world import list_worlds
from uhlm_ros.experiments import cli
from uhlm_ros.experiments.cells import cell_path, SweepConfig, world_label
from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.registry import CONDITIONS, HELD_OUT_WORLDS
from uhlm_ros.experiments.tune import score

HERE = os.path.dirname(__file__)
BAY = os.path.join(HERE, 'worlds', 'bay.yaml')


def test_custom_world_path_runs_end_to_end(tmp_path):
    out = str(tmp_path / 'sweep')
    rc = cli.main(['--conditions', 'rules_map,bug2', '--worlds', BAY + ',one_obstacle',
                   '--seeds', '1', '--episodes', '1', '--repeat', '0', '--workers', '1',
                   '--out', out, '--no-progress'])
    assert rc == 0
    with open(cell_path(out, 'rules_map', BAY, 0)) as f:
        record = json.load(f)
    assert record['world'] == 'bay' and 'world_file' in record['signature']
    assert record['critic']['goal_award'] == 0.0
    assert 'award_components' in record['phases']['learn']
    report = open(os.path.join(out, 'report.md')).read()
    assert '| bay |' in report or ' bay ' in report


def test_invalid_world_file_exits_2_before_computing(tmp_path, capsys):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('size: [10.0, 10.0]\nrobot: {radius: -0.2, start: [1.0, 1.0, 0.0]}\n'
                   'goal: {position: [8.0, 8.0]}\n')
    out = tmp_path / 'out'
    rc = cli.main(['--conditions', 'rules_map', '--worlds', 'one_obstacle,' + str(bad),
                   '--seeds', '1', '--episodes', '1', '--out', str(out), '--no-progress'])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'broken.yaml' in err[0] and 'radius' in err[0]
    assert not out.exists()                           # nothing was computed
    rc = cli.main(['--conditions', 'rules_map', '--worlds', str(tmp_path / 'missing.yaml'),
                   '--out', str(out), '--no-progress'])
    assert rc == 2 and 'missing.yaml' in capsys.readouterr().err and not out.exists()


def test_new_held_out_worlds_are_known_and_refused_for_tuning(tmp_path):
    assert {'u_trap', 'cluttered', 'double_u', 'maze'} <= set(HELD_OUT_WORLDS)
    assert set(HELD_OUT_WORLDS) <= set(list_worlds())
    with pytest.raises(ValueError, match='held-out'):
        score('rules', {}, ('maze',), seeds=(100,), episodes=1)
    # a copy of a held-out world under another path is refused too
    copy = tmp_path / 'renamed.yaml'
    copy.write_text(open(os.path.join(HERE, '..', 'sim_node', 'worlds',
                                      'double_u.yaml')).read())
    with pytest.raises(ValueError, match='held-out'):
        score('rules', {}, (str(copy),), seeds=(100,), episodes=1)


def test_world_labels_must_be_unique(tmp_path):
    other = tmp_path / 'one_obstacle.yaml'
    other.write_text(open(BAY).read())
    with pytest.raises(ValueError, match='share the name'):
        SweepConfig(conditions=('rules_map',), worlds=('one_obstacle', str(other)), seeds=1)
    assert world_label(str(other)) == 'one_obstacle'


# Recorded with the code before the boundary rule base existed (commit f002f37), seed 1, 3
# episodes: [outcome, steps, path length, collisions, awards +, awards -, clusters].
# rules:=simple must reproduce them (the paper study of docs/results.md).
LITERAL_FIGURES = {
    ('mlp_art_rl', 'one_obstacle', (('iterations', 1),)): [
        ['timeout', 240, 59.219776942, 4, 165, 74, 1],
        ['timeout', 240, 59.993146343, 0, 120, 120, 12],
        ['timeout', 240, 59.745031099, 0, 167, 73, 14]],
    ('qlearning', 'u_trap', ()): [
        ['timeout', 240, 51.945322379, 2, 128, 77, 0],
        ['timeout', 240, 54.494574188, 0, 129, 89, 0],
        ['timeout', 240, 52.994973985, 0, 126, 86, 0]],
    ('rules', 'multi_obstacle', ()): [
        ['goal', 94, 23.424478357, 0, 94, 0, 0], ['goal', 96, 23.734870166, 2, 96, 0, 0],
        ['goal', 91, 22.618285906, 0, 91, 0, 0]],
}


@pytest.mark.parametrize('learner,world,controller', sorted(LITERAL_FIGURES))
def test_simple_rules_reproduce_the_literal_figures(learner, world, controller):
    cfg = RunConfig(world=world, episodes=3, seed=1, learner=learner,
                    controller=dict(controller, rules='simple'))
    rec, _ = run_headless(cfg)
    got = [[e.outcome, e.steps, round(e.path_length, 9), e.collisions, e.awards_pos,
            e.awards_neg, e.clusters_total] for e in rec.episodes]
    assert got == LITERAL_FIGURES[(learner, world, controller)]


def test_the_paper_study_pins_the_simple_rules():
    from uhlm_ros.experiments.registry import STUDIES
    for name in STUDIES['paper'].conditions:
        assert CONDITIONS[name].rules == 'simple', name
        assert CONDITIONS[name].controller()['rules'] == 'simple', name
    assert CONDITIONS['bug2'].rules == 'bug2'
