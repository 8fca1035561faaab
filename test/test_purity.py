"""The pure model, navigation, experiment and simulation code never imports rclpy."""
import subprocess
import sys

import pytest

PURE = ('uhlm_ros.models', 'uhlm_ros.navigation.features', 'uhlm_ros.navigation.actions',
        'uhlm_ros.navigation.policy', 'uhlm_ros.navigation.award', 'uhlm_ros.navigation.agent',
        'uhlm_ros.learners', 'uhlm_ros.learners.wrappers', 'uhlm_ros.navigation.map_memory',
        'uhlm_ros.navigation.wire', 'uhlm_ros.navigation.loop', 'uhlm_ros.params',
        'uhlm_ros.nodes.docs', 'uhlm_ros.experiments.headless',
        'uhlm_ros.experiments.headless_bag', 'uhlm_ros.runlog',
        'uhlm_ros.records',
        'sim_node.records', 'sim_node.world', 'sim_node.plotting')


@pytest.mark.parametrize('module', PURE)
def test_module_imports_without_rclpy(module):
    code = ('import sys, importlib; importlib.import_module(%r); '
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rcl_interfaces", "sensor_msgs", "geometry_msgs")]; '
            'print(bad); sys.exit(1 if bad else 0)' % module)
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
