"""The code follows the ament style (flake8 with ament's settings, from setup.cfg)."""
import os
import subprocess
import sys

ROOT = os.path.join(os.path.dirname(__file__), '..')


def test_flake8_is_clean():
    proc = subprocess.run([sys.executable, '-m', 'flake8', 'uhlm_ros', 'sim_node', 'test',
                           'benchmarks', 'setup.py'], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, 'flake8:\n' + proc.stdout + proc.stderr
