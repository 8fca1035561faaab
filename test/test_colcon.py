"""colcon build and colcon build --symlink-install of a copy of this tree in a scratch workspace.

colcon (requirements.txt) runs the interpreter it is installed in, so it builds with this venv.
Each layout must hold the same `ros2 run` executables as the pip one (setup.py's EXECUTABLES),
run by this interpreter, and a sourced workspace must import its own copy of the package.
.ci/colcon goes further (a node publishes, a graph episode, colcon test of the whole suite).
"""
import os
import shutil
import subprocess
import sys

import pytest
from test_packaging import ROOT, setup_py_table

pytestmark = pytest.mark.slow
IGNORE = shutil.ignore_patterns('.venv*', '.git', 'build', 'install', 'log', 'runs', 'results',
                                '__pycache__', '.pytest_cache', '*.egg-info')


def sourced(ws, command):
    """Run `command` (sh) in workspace `ws` after `. install/setup.sh`, as a ROS user would."""
    env = {k: v for k, v in os.environ.items()
           if k not in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'PYTHONPATH')}
    return subprocess.run(['sh', '-c', '. install/setup.sh && ' + command], cwd=str(ws),
                          env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('symlink', [False, True], ids=['install', 'symlink-install'])
def test_colcon_build_installs_the_ros2_run_executables(tmp_path, symlink):
    pytest.importorskip('colcon_core')
    shutil.copytree(ROOT, tmp_path / 'src' / 'uhlm_ros', ignore=IGNORE)
    cmd = [sys.executable, '-m', 'colcon', 'build'] + (['--symlink-install'] if symlink else [])
    env = {k: v for k, v in os.environ.items() if k != 'AMENT_PREFIX_PATH'}
    proc = subprocess.run(cmd, cwd=str(tmp_path), env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lib = tmp_path / 'install' / 'uhlm_ros' / 'lib' / 'uhlm_ros'
    table = setup_py_table('EXECUTABLES')
    assert sorted(os.listdir(lib)) == sorted(table)
    for name in table:
        assert os.access(lib / name, os.X_OK)
        assert "py='%s'" % sys.executable in (lib / name).read_text(), name
    share = tmp_path / 'install' / 'uhlm_ros' / 'share' / 'uhlm_ros'
    assert (share / 'package.xml').is_file() and (share / 'worlds' / 'one_obstacle.yaml').is_file()
    assert (share / 'package.xml').is_symlink() == symlink

    # `ros2 run uhlm_ros uhlm_graph --help` in the sourced workspace
    run = sourced(tmp_path, 'install/uhlm_ros/lib/uhlm_ros/uhlm_graph --help')
    assert run.returncode == 0 and run.stdout.startswith('usage:'), run.stdout + run.stderr
    # ... and the package it imports is the workspace's (symlink: the source copy itself)
    run = sourced(tmp_path, '"%s" -P -c "import uhlm_ros; print(uhlm_ros.__file__)"'
                  % sys.executable)
    assert run.returncode == 0, run.stderr
    where = os.path.realpath(run.stdout.strip())
    inside = tmp_path / ('src' if symlink else 'install')
    assert where.startswith(os.path.realpath(str(inside)) + os.sep), where
