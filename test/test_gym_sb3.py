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


def _example():
    spec = importlib.util.spec_from_file_location('sb3_dqn_example', EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
