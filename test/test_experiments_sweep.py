"""A very reduced sweep end to end: parallel cells, resumable, a complete report folder."""
import csv
import json
import os

import pytest

from uhlm_ros.experiments import cli
from uhlm_ros.experiments.cells import cell_path, SweepConfig
from uhlm_ros.experiments.sweep import run_sweep

CONDITIONS = 'mlp_art_rl_1,qlearning_simple,rules_simple'
WORLDS = 'one_obstacle,u_trap'


@pytest.fixture(scope='module')
def sweep_dir(tmp_path_factory):
    out = str(tmp_path_factory.mktemp('sweep'))
    rc = cli.main(['--conditions', CONDITIONS, '--worlds', WORLDS, '--seeds', '1',
                   '--episodes', '3', '--repeat', '1', '--workers', '2', '--out', out,
                   '--no-progress'])
    assert rc == 0
    return out


def test_report_folder_is_complete(sweep_dir):
    for name in ('report.md', 'episodes.csv', 'runs.csv', 'summary.csv', 'learning_curves.csv',
                 'sample_efficiency.csv', 'repeat.csv', 'learning_curves.png',
                 'metric_bars.png', 'trajectories_grid.png',
                 'paths_mlp_art_rl_1_one_obstacle_learn.png'):
        path = os.path.join(sweep_dir, name)
        assert os.path.getsize(path) > 0, name
    report = open(os.path.join(sweep_dir, 'report.md')).read()
    for section in ('## Headline', '## Claims of the paper', '## Per world',
                    '## Sample efficiency', '## Repeat from new start positions', '## Files'):
        assert section in report
    assert 'held out of all tuning: u_trap' in report
    with open(os.path.join(sweep_dir, 'episodes.csv')) as f:
        rows = list(csv.DictReader(f))
    # 3 conditions x 2 worlds x 1 seed x (3 learning + 1 frozen + 1 unfrozen) episodes
    assert len(rows) == 3 * 2 * 5
    assert {r['phase'] for r in rows} == {'learn', 'frozen', 'unfrozen'}
    with open(os.path.join(sweep_dir, 'sample_efficiency.csv')) as f:
        eff = list(csv.DictReader(f))
    assert all(r['episodes_to_90pct_over_10'] == 'not reached' for r in eff)   # 3 < window


def test_resumable_and_signature_checked(sweep_dir):
    config = SweepConfig(conditions=tuple(CONDITIONS.split(',')), worlds=tuple(WORLDS.split(',')),
                         seeds=1, episodes=3, repeat=1)
    records, computed = run_sweep(config, sweep_dir, workers=1, progress=False)
    assert computed == 0 and len(records) == 6
    path = cell_path(sweep_dir, 'rules_simple', 'u_trap', 0)
    before = json.load(open(path))
    os.remove(path)
    records, computed = run_sweep(config, sweep_dir, workers=1, progress=False)
    assert computed == 1
    after = json.load(open(path))
    # deterministic: the recomputed cell has the same episodes (wall time aside)
    strip = [{k: v for k, v in e.items() if k != 'wall_time'}
             for e in before['phases']['learn']['episodes']]
    assert strip == [{k: v for k, v in e.items() if k != 'wall_time'}
                     for e in after['phases']['learn']['episodes']]
    assert config.code and len(config.code) == 12
    changed = SweepConfig(conditions=('rules_simple',), worlds=('one_obstacle',), seeds=1,
                          episodes=3, repeat=1, code='0' * 12)
    _, computed = run_sweep(changed, sweep_dir, workers=1, progress=False)
    assert computed == 1                      # cells of other code are not reused
    other = SweepConfig(conditions=('rules_simple',), worlds=('u_trap',), seeds=1, episodes=2,
                        repeat=0)
    _, computed = run_sweep(other, sweep_dir, workers=1, progress=False)
    assert computed == 1                      # another protocol is not mistaken for this one


def test_cli_rejects_bad_arguments(capsys):
    assert cli.main(['--conditions', 'nope', '--out', '/nonexistent/x']) == 2
    assert 'unknown condition' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(['--help'])
    assert '--quick' in capsys.readouterr().out


def test_tuning_refuses_held_out_worlds():
    from uhlm_ros.experiments.registry import HELD_OUT_WORLDS
    from uhlm_ros.experiments.tune import score, TUNING_SEEDS, tuning_worlds
    assert not set(tuning_worlds()) & set(HELD_OUT_WORLDS)
    assert len(HELD_OUT_WORLDS) >= 2 and min(TUNING_SEEDS) >= 10    # sweep seeds are 0..9
    with pytest.raises(ValueError, match='held-out'):
        score('rules', {}, ('one_obstacle', 'u_trap'), seeds=(100,), episodes=1)


def test_the_code_fingerprint_covers_every_module_a_headless_run_loads():
    """A cell is reused while the fingerprint is unchanged: a module its result depends on but
    the fingerprint misses (boundary.py was one) would let a resumed sweep reuse stale cells.
    A fresh interpreter runs one cell the way a sweep worker does and lists what it loaded."""
    import subprocess
    import sys

    from uhlm_ros.experiments.cells import fingerprint_paths
    probe = ("import json, sys\n"
             "from uhlm_ros.experiments.cells import run_cell, SweepConfig\n"
             "run_cell(SweepConfig(conditions=('uhlm_memory', 'rules_map'), worlds=('u_trap',),"
             " seeds=1, episodes=2, repeat=1), 'uhlm_memory', 'u_trap', 0)\n"
             "print(json.dumps({n: getattr(m, '__file__', None) for n, m in sys.modules.items()"
             " if n.split('.')[0] in ('uhlm_ros', 'sim_node')}))\n")
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    covered = {os.path.realpath(p) for p in fingerprint_paths()}
    # Modules that cannot change a cell's result: progress display, DDS set-up.
    display = {'uhlm_ros.progress', 'sim_node.dds_env'}
    missing = sorted(name for name, path in loaded.items()
                     if path and not path.endswith('__init__.py') and name not in display
                     and os.path.realpath(path) not in covered)
    assert not missing, missing
    assert 'uhlm_ros.navigation.boundary' in loaded
    assert any(p.endswith(os.path.join('worlds', 'maze.yaml')) for p in covered)
