"""The regression script: a changed episode is reported with its cell; digests are stable."""
import json

from uhlm_ros.experiments import regression


def test_compare_reports_a_changed_episode_with_its_cell():
    stored = {'a': [['learn', '1'], ['learn', '2'], ['frozen', '3']], 'b': [['learn', '4']]}
    now = {'a': [['learn', '1'], ['learn', 'x'], ['frozen', '3']], 'b': [['learn', '4']]}
    lines = regression.compare(stored, now)
    assert lines == ['a: episode 2 (learn) changed: 2 -> x']
    assert regression.compare(stored, stored) == []


def test_compare_reports_missing_and_extra_episodes_and_unrecorded_cells():
    stored = {'a': [['learn', '1'], ['learn', '2']]}
    now = {'a': [['learn', '1']], 'c': [['learn', '9']]}
    lines = regression.compare(stored, now)
    assert 'a: episode 2 (learn) changed: 2 -> absent' in lines
    assert 'c: not recorded' in lines


def test_a_real_cell_is_deterministic_and_a_change_shows(tmp_path):
    cell = regression.Cell('tiny', 'one_obstacle', 'mlp_art_rl', 0, {'rules': 'simple'},
                           episodes=1, frozen=1)
    first = regression.compute([cell])
    assert [p for p, _ in first['tiny']] == ['learn', 'frozen']
    assert regression.compare(first, regression.compute([cell])) == []
    other = regression.Cell('tiny', 'one_obstacle', 'mlp_art_rl', 1, {'rules': 'simple'},
                            episodes=1, frozen=1)
    lines = regression.compare(first, regression.compute([other]))
    assert lines and all(line.startswith('tiny: episode') for line in lines)


def test_main_compare_exits_1_on_a_change(tmp_path, capsys):
    path = tmp_path / 'd.json'
    assert regression.main(['record', '--file', str(path), '--cells', 'paper_rules']) == 0
    data = json.loads(path.read_text())
    data['cells']['paper_rules'][0][1] = 'changed'
    path.write_text(json.dumps(data))
    assert regression.main(['compare', '--file', str(path), '--cells', 'paper_rules']) == 1
    assert 'paper_rules: episode 1 (learn) changed' in capsys.readouterr().out
    assert regression.main(['compare', '--file', str(path), '--cells', 'nope']) == 2


def test_every_cell_name_is_unique():
    names = [c.name for c in regression.CELLS]
    assert len(names) == len(set(names))
