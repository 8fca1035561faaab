"""ament_python package uhlm_ros: UHLM models, navigation, nodes and the pymunk simulator."""
import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'uhlm_ros'

# name -> module whose main() starts it. One list for console scripts and `ros2 run` wrappers.
EXECUTABLES = {
    'sim_node': 'sim_node.node',
    'controller_node': 'uhlm_ros.nodes.controller_node',
    'critic_node': 'uhlm_ros.nodes.critic_node',
    'uhlm-graph': 'uhlm_ros.graph',
    'uhlm-demo': 'uhlm_ros.demo',
    'uhlm-experiments': 'uhlm_ros.experiments.cli',
}

# Pinned as in requirements.txt; `pip install .[dask]` / `.[gym]`.
EXTRAS = {
    'dask': ['dask[distributed]==2026.11.0', 'distributed==2026.11.0'],
    'gym': ['gymnasium==1.4.0'],
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'sim_node': ['worlds/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/worlds', sorted(glob.glob('sim_node/worlds/*.yaml'))),
        ('share/' + PACKAGE + '/msg_docs', sorted(glob.glob('msg_docs/*.md'))),
        # pip ignores setup.cfg's install_scripts, so `ros2 run uhlm_ros X` would find nothing
        # in <prefix>/lib/uhlm_ros; these shell wrappers (generated in scripts/lib) fill it.
        ('lib/' + PACKAGE, sorted(glob.glob(os.path.join('scripts', 'lib', '*')))),
    ],
    install_requires=['setuptools'],
    # Optional extras, pinned like requirements.txt (which `make` installs, extras included).
    extras_require=EXTRAS,
    zip_safe=True,
    maintainer='uhlm_ros developers',
    maintainer_email='dev@uhlm-ros.invalid',
    description='ROS 2 node suite for the Unsupervised Hybrid Learning Model (MLP-ART-RL).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['%s = %s:main' % (name, mod) for name, mod in EXECUTABLES.items()],
        'gymnasium.envs': ['uhlm_ros = uhlm_ros.gym:register_envs'],
    },
)
