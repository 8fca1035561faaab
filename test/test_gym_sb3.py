"""examples/sb3_dqn.py: a clean one-line exit without Stable-Baselines3, the report's CSV
columns, lint; a short real training run where Stable-Baselines3 is installed."""
import csv
import importlib.util
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from uhlm_ros.experiments.aggregate import EPISODE_COLUMNS

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
EXAMPLE = os.path.join(ROOT, 'examples', 'sb3_dqn.py')


def _load(path, name):
    """An example script imported as a module (examples/ is not a package)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _example():
    return _load(EXAMPLE, 'sb3_dqn_example')


def test_without_sb3_one_line_and_exit_0(tmp_path):
    # None in sys.modules makes `import stable_baselines3` fail even where it is installed.
    code = ('import sys, runpy; sys.modules["stable_baselines3"] = None; '
            'sys.argv = ["sb3_dqn.py", "--out", %r]; '
            'runpy.run_path(%r, run_name="__main__")' % (str(tmp_path / 'out'), EXAMPLE))
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and 'stable_baselines3 is not installed' in lines[0]
    assert proc.stderr == '' and not (tmp_path / 'out').exists()


def test_episode_log_writes_the_report_columns(tmp_path):
    ex = _example()
    env = ex.EpisodeLog(gym.make('UHLMNav-v0', episode_timeout=5.0))
    rng = np.random.default_rng(0)
    env.reset(seed=3)
    for phase in ('learn', 'learn', 'frozen'):
        env.phase = phase
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(int(rng.integers(4)))
            done = terminated or truncated
        env.reset()
    path = ex.write_episodes(str(tmp_path / 'episodes.csv'), env.rows, 'sb3_dqn', 'one_obstacle',
                             3)
    with open(path) as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert tuple(reader.fieldnames) == EPISODE_COLUMNS
    expected = [('learn', '0'), ('learn', '1'), ('frozen', '0')]
    assert [(r['phase'], r['episode']) for r in rows] == expected
    assert all(r['condition'] == 'sb3_dqn' and r['seed'] == '3' for r in rows)
    assert [int(r['steps']) for r in rows] == [e['steps'] for e in env.rows] == [10, 10, 10]
    assert rows[0]['outcome'] == 'timeout' and rows[0]['success'] == 'False'


def test_example_is_lint_clean():
    proc = subprocess.run([sys.executable, '-m', 'flake8', 'examples'], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
def test_short_dqn_training_where_sb3_is_installed(tmp_path):
    pytest.importorskip('stable_baselines3')
    ex = _example()
    out = tmp_path / 'run'
    assert ex.main(['--timesteps', '1500', '--episodes', '2', '--out', str(out)]) == 0
    with open(out / 'episodes.csv') as f:
        rows = list(csv.DictReader(f))
    assert [r['phase'] for r in rows].count('frozen') == 2
    assert rows[0]['phase'] == 'learn' and rows[0]['condition'] == 'sb3_dqn'


def test_set_options_are_read_as_yaml_and_checked():
    ex = _example()
    assert ex.env_options(['visibility=off', 'episode_timeout=30', 'stop_on_collision=true']) \
        == dict(visibility='off', episode_timeout=30, stop_on_collision=True)
    with pytest.raises(SystemExit, match='NAME=VALUE'):
        ex.env_options(['visibility'])


COMPARE = os.path.join(ROOT, 'examples', 'compare_episodes.py')


def _compare():
    return _load(COMPARE, 'compare_episodes_example')


def _experiments_csv(path, condition, successes):
    """An episodes.csv as uhlm-experiments writes it (report._write_csv: bools as True/False,
    NaN as empty), one seed per list of successes."""
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(EPISODE_COLUMNS)
        for seed, run in enumerate(successes):
            for e, ok in enumerate(run):
                row = dict(condition=condition, world='one_obstacle', seed=seed, phase='learn',
                           episode=e, outcome='goal' if ok else 'timeout', success=ok,
                           steps=50 if ok else 240, path_length=12.0, straight_line=10.0,
                           path_ratio=1.2 if ok else float('nan'), collisions=0, turns=4,
                           turns_per_m=0.3, clusters_created=1, clusters_total=3,
                           awards_pos=30, awards_neg=5, wall_time=0.1)
                w.writerow(['' if isinstance(v, float) and v != v else v
                            for v in (row[k] for k in EPISODE_COLUMNS)])


def test_compare_puts_the_dqn_rows_beside_the_experiments(tmp_path, capsys):
    """The SB3 example's episodes.csv and an uhlm-experiments one read into one table with
    the report's aggregation (per-seed means, then an interval over seeds)."""
    ex, cmp_ = _example(), _compare()
    exp = tmp_path / 'experiments.csv'
    _experiments_csv(exp, 'rules', [[True, True], [True, False]])
    env = ex.EpisodeLog(gym.make('UHLMNav-v0', episode_timeout=5.0))
    env.reset(seed=3)
    for _ in range(2):
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(3)      # turn in place: a timeout
            done = terminated or truncated
        env.reset()
    dqn = ex.write_episodes(str(tmp_path / 'dqn.csv'), env.rows, 'sb3_dqn', 'one_obstacle', 0)
    assert cmp_.main([str(exp), dqn, '--metrics', 'success,steps']) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == ('| condition | one_obstacle: success rate | '
                        'one_obstacle: steps per episode |')
    assert lines[2].startswith('| rules | 0.75 [') and '(n=2)' in lines[2]   # seeds 1.0, 0.5
    assert lines[3] == '| sb3_dqn | 0.00 (n=1) | 10 (n=1) |'
    assert len(lines) == 4


def test_compare_gives_one_line_for_a_bad_file(tmp_path, capsys):
    cmp_ = _compare()
    bad = tmp_path / 'bad.csv'
    bad.write_text('condition,world\nx,y\n')
    assert cmp_.main([str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'not an episodes.csv' in err[0] and 'seed' in err[0]
    assert cmp_.main([str(tmp_path / 'missing.csv')]) == 2
    assert cmp_.main([str(bad), '--metrics', 'speed']) == 2
    assert 'unknown metric(s) speed' in capsys.readouterr().err
