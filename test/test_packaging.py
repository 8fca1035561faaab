"""The installed package is where `ros2 run` and the ament index look for it."""
import os
import stat
import sys

import pytest

NODES = ('sim_node', 'controller_node', 'critic_node')


@pytest.fixture
def prefix(monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)
    return sys.prefix


def test_ament_index_has_package(prefix):
    ament_index_python = pytest.importorskip('ament_index_python')
    assert ament_index_python.get_package_prefix('uhlm_ros') == prefix
    share = ament_index_python.get_package_share_directory('uhlm_ros')
    assert os.path.isfile(os.path.join(share, 'package.xml'))
    assert os.path.isfile(os.path.join(share, 'worlds', 'one_obstacle.yaml'))


@pytest.mark.parametrize('name', NODES)
def test_ros2_run_executables(prefix, name):
    """`ros2 run uhlm_ros NAME` runs <prefix>/lib/uhlm_ros/NAME: it must be an executable."""
    from ament_index_python import get_package_prefix
    path = os.path.join(get_package_prefix('uhlm_ros'), 'lib', 'uhlm_ros', name)
    assert os.path.isfile(path), path
    assert os.stat(path).st_mode & stat.S_IXUSR


def test_package_xml_declares_message_deps():
    import xml.etree.ElementTree as ET
    root = ET.parse(os.path.join(os.path.dirname(__file__), '..', 'package.xml')).getroot()
    assert root.get('format') == '3'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    for pkg in ('rclpy', 'sensor_msgs', 'nav_msgs', 'geometry_msgs', 'std_msgs', 'std_srvs',
                'rosgraph_msgs', 'visualization_msgs', 'diagnostic_msgs'):
        assert pkg in deps, pkg
