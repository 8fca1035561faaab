"""Moved to :mod:`uhlm_ros.runlog` (the graph uses it too); kept so old imports still work."""
from uhlm_ros.runlog import *  # noqa: F401,F403
from uhlm_ros.runlog import jsonable, plot_run, RunRecorder  # noqa: F401
