"""python -m uhlm_ros.graph: the same as uhlm-graph."""
from uhlm_ros.graph.cli import main

main()
