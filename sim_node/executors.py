"""The executor every process of the graph spins (the nodes and uhlm-graph's monitor), behind one
switch: ``--executor events|single``. Importing this module does not import rclpy.
"""


EXECUTORS = ('events', 'single')
# The default: rclpy's C++ EventsExecutor (rclpy.experimental, shipped with the pinned 7.1.6).
# benchmarks/bench_graph.py measures the lockstep graph and the DDS ping-pong with both, side by
# side (docs/architecture.md gives the figures).
DEFAULT_EXECUTOR = 'events'
# The EventsExecutor's spin_once is always given this timeout (see create_executor): it bounds
# how long a stop request waits for an idle executor, at 10 wake-ups per second when idle.
EVENTS_SPIN_S = 0.1


def check_executor(kind):
    """``kind`` if it names an executor, else ValueError with the one-line reason."""
    if kind not in EXECUTORS:
        raise ValueError('--executor must be one of %s, got %r' % ('|'.join(EXECUTORS), kind))
    return kind


class Spinner:
    """An executor and the one way this project spins it: ``spin_once()`` from a worker thread,
    ``wake()`` from any thread (a signal handler's stop request), ``shutdown()``.

    What the EventsExecutor of rclpy 7.1.6 lacks, found by test/test_nodes_executor.py and
    worked round here only:

    * guard conditions: its spin raises "Guard conditions not supported" for a node that has
      one, so ``wake()`` has none to trigger; instead its ``spin_once`` always has a timeout
      (EVENTS_SPIN_S), and a stop is seen within that time;
    * untimed, ``spin()`` and ``spin_once()`` dispatch nothing: a 10 ms timer fires 0 times
      in 1 s (the lockstep and award timeouts never would), and ``spin()`` keeps a core busy
      meanwhile; so ``spin()`` is never called and ``spin_once`` always gets a timeout.

    Timers on ROS time (``use_sim_time``), steady-clock timers, services and clients work the
    same with both.
    """

    def __init__(self, kind=DEFAULT_EXECUTOR, context=None):
        self.kind = check_executor(kind)
        self.node = None
        self._guard = None
        if kind == 'events':
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=context)
        else:
            from rclpy.executors import SingleThreadedExecutor
            self.executor = SingleThreadedExecutor(context=context)

    def add_node(self, node):
        self.node = node
        self.executor.add_node(node)
        if self.kind == 'single':
            self._guard = node.create_guard_condition(lambda: None)

    def remove_node(self, node):
        self.executor.remove_node(node)

    def get_nodes(self):
        return list(self.executor.get_nodes())

    def spin_once(self, timeout_sec=None):
        """One wake-up: the EventsExecutor returns after one callback or its timeout (at most
        EVENTS_SPIN_S when ``timeout_sec`` is None), the other after one callback or
        ``timeout_sec``."""
        if self.kind == 'events':
            timeout_sec = EVENTS_SPIN_S if timeout_sec is None else timeout_sec
        self.executor.spin_once(timeout_sec=timeout_sec)

    def wake(self):
        """Make a waiting ``spin_once`` return (at once with the SingleThreadedExecutor, within
        EVENTS_SPIN_S with the EventsExecutor)."""
        if self._guard is not None:
            self._guard.trigger()

    def shutdown(self, timeout_sec=1.0):
        return self.executor.shutdown(timeout_sec=timeout_sec)


def create_executor(kind=DEFAULT_EXECUTOR, context=None):
    """A :class:`Spinner` of ``kind`` ('events' or 'single') on ``context``."""
    return Spinner(kind, context)
