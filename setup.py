"""ament_python package uhlm_ros: UHLM models, navigation, nodes and the pymunk simulator.

Executables. ``ros2 run uhlm_ros NAME`` runs ``<prefix>/lib/uhlm_ros/NAME``. The same six names
(``EXECUTABLES``) land there in both layouts, as small launchers written by this file:

* pip (a wheel): as data files. pip ignores setup.cfg's ``[install]``, and a console script would
  go on PATH, so the nodes are not console scripts. On PATH go only the hyphenated aliases of the
  tools (``ALIASES``: ``uhlm-graph``, ``uhlm-experiments``, ``uhlm-demo``).
* colcon (``setup.py install`` / ``setup.py develop`` for ``--symlink-install``): by the
  ``install_scripts`` and ``develop`` commands below into setup.cfg's ``lib/uhlm_ros``, instead of
  setuptools' entry-point scripts, so that the aliases do not add names there either.

A launcher runs ``<prefix>/bin/python3`` when the prefix is a venv (pip), else the interpreter
that built it (colcon) or, for a wheel, ``python3``. ``-P`` keeps the current directory (a source
checkout) off ``sys.path``, so the installed package is what runs.
"""
import glob
import os
import stat
import sys

from setuptools import find_packages, setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.develop import develop
from setuptools.command.editable_wheel import editable_wheel
from setuptools.command.install_scripts import install_scripts

PACKAGE = 'uhlm_ros'

# `ros2 run uhlm_ros NAME` -> module whose main() it runs. The one table of executables.
EXECUTABLES = {
    'sim_node': 'sim_node.node',
    'controller_node': 'uhlm_ros.nodes.controller_node',
    'critic_node': 'uhlm_ros.nodes.critic_node',
    'uhlm_graph': 'uhlm_ros.graph',
    'uhlm_experiments': 'uhlm_ros.experiments.cli',
    'uhlm_demo': 'uhlm_ros.demo',
}
# Console scripts on PATH for a pip install (aliases of the tools above; never the nodes).
ALIASES = {name.replace('_', '-'): name
           for name in ('uhlm_graph', 'uhlm_experiments', 'uhlm_demo')}

# Pinned as in requirements.txt (test/test_packaging.py checks it); `pip install .[dask]` etc.
# 'test' is what colcon test looks for to run pytest.
EXTRAS = {
    'dask': ['dask[distributed]==2026.11.0', 'distributed==2026.11.0'],
    'gym': ['gymnasium==1.4.0'],
    'images': ['scikit-learn==1.9.1'],
    'sb3': ['stable-baselines3==2.9.2', 'torch==2.13.0'],        # requirements-sb3.txt
    'test': ['pytest==9.2.0', 'pytest-timeout==2.4.0', 'flake8==7.5.0',
             'flake8-import-order==0.19.2', 'websocket-client==1.9.2'],
    'viz': ['foxglove-sdk==0.30.3'],            # uhlm-graph --foxglove (no dependencies)
}

LAUNCHER = """\
#!/bin/sh
# `ros2 run {package} {name}`: runs {module}:main (written by {package}'s setup.py).
here=$(cd "$(dirname "$0")" && pwd)
py="$here/../../bin/python3"
[ -x "$py" ] || py='{python}'
exec "$py" -P -c 'import sys; sys.argv[0] = sys.argv.pop(1); from {module} import main; \
sys.exit(main())' "$0" "$@"
"""


def write_launchers(directory, python):
    """Write one launcher per EXECUTABLES entry into `directory`; return their paths."""
    os.makedirs(directory, exist_ok=True)
    paths = []
    for name, module in sorted(EXECUTABLES.items()):
        path = os.path.join(directory, name)
        if os.path.islink(path):        # never write through a link into a source tree
            os.unlink(path)
        with open(path, 'w') as f:
            f.write(LAUNCHER.format(package=PACKAGE, name=name, module=module, python=python))
        os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        paths.append(path)
    return paths


def add_launcher_data_files(distribution):
    """A wheel (pip): the launchers travel as data files into <prefix>/lib/uhlm_ros/."""
    entry = ('lib/' + PACKAGE, write_launchers(os.path.join('build', 'uhlm_ros_launchers'),
                                               'python3'))
    if entry not in distribution.data_files:
        distribution.data_files.append(entry)


class BdistWheel(bdist_wheel):
    """pip install ."""

    def run(self):
        add_launcher_data_files(self.distribution)
        super().run()


class EditableWheel(editable_wheel):
    """pip install -e ."""

    def run(self):
        add_launcher_data_files(self.distribution)
        super().run()


class InstallScripts(install_scripts):
    """colcon build: launchers into setup.cfg's install_scripts (lib/uhlm_ros), no aliases."""

    def run(self):
        if self.no_ep:                  # a wheel: pip writes the aliases, data files the rest
            return super().run()
        self.no_ep = True
        super().run()
        self.outfiles += write_launchers(self.install_dir, sys.executable)


class Develop(develop):
    """colcon build --symlink-install: the same launchers into setup.cfg's script_dir."""

    def install_wrapper_scripts(self, dist):
        write_launchers(self.script_dir, sys.executable)


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'sim_node': ['worlds/*.yaml', 'fastdds_udp_localhost.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml', 'LICENSE']),
        ('share/' + PACKAGE + '/worlds', sorted(glob.glob('sim_node/worlds/*.yaml'))),
        ('share/' + PACKAGE + '/msg_docs', sorted(glob.glob('msg_docs/*.md'))),
        ('share/' + PACKAGE + '/foxglove', sorted(glob.glob('viz/foxglove/*.json'))),
    ],
    install_requires=['setuptools'],
    extras_require=EXTRAS,
    zip_safe=True,
    maintainer='uhlm_ros developers',
    maintainer_email='dev@uhlm-ros.invalid',
    description='ROS 2 node suite for the Unsupervised Hybrid Learning Model (MLP-ART-RL).',
    license='Apache-2.0',
    cmdclass={'bdist_wheel': BdistWheel, 'editable_wheel': EditableWheel,
              'install_scripts': InstallScripts, 'develop': Develop},
    entry_points={
        'console_scripts': ['%s = %s:main' % (alias, EXECUTABLES[name])
                            for alias, name in ALIASES.items()],
        'gymnasium.envs': ['uhlm_ros = uhlm_ros.gym:register_envs'],
    },
)
