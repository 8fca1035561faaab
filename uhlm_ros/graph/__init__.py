"""uhlm-graph and the Python API over a running graph.

* :mod:`.cli`: the ``uhlm-graph`` command (``main`` is its console entry point);
* :mod:`.supervision`: the layout (namespace, remappings) and the node processes;
* :mod:`.monitor`: :class:`GraphMonitor`, a plain Python facade over a running graph.
"""
from uhlm_ros.graph.cli import main, parse_args, run

__all__ = ['GraphMonitor', 'main', 'parse_args', 'run']


def __getattr__(name):
    # GraphMonitor imports rclpy on use only, so `uhlm-graph --help` stays quick.
    if name == 'GraphMonitor':
        from uhlm_ros.graph.monitor import GraphMonitor
        return GraphMonitor
    raise AttributeError(name)
