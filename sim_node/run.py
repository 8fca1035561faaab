"""One main() idiom for every node of the graph (the sim included; free of uhlm_ros).

:func:`run_node` is demo_nodes_py's ``main()`` made deterministic at shutdown:

* ``--help`` / ``-h`` before ``--ros-args`` prints the node's parameters and exits 0;
* a refused start-up parameter (wrong type, out of range, a ValueError from the node) prints one
  line naming it and exits 2, with no traceback;
* SIGUSR1 prints every thread's stack (faulthandler) and the node runs on;
* SIGINT and SIGTERM only set a flag and wake the executor (rclpy's own handlers are not
  installed, so no KeyboardInterrupt can land in the middle of a callback or of the clean-up);
  the node then runs ``before_destroy`` (the controller saves its model), is destroyed, and the
  process exits 0;
* ``--executor events|single`` picks rclpy's executor (:func:`create_executor`: the C++
  ``EventsExecutor`` by default, or the pure-Python ``SingleThreadedExecutor``).

The executor spins in a worker thread while the main thread waits for it: Python runs signal
handlers in the main thread only, and a main thread blocked in rcl_wait would not run them until
the next message. No timer polls.
"""
import faulthandler
import gc
import math
import os
import signal
import sys
import threading
import time
import traceback

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from sim_node.dds_env import udp_localhost
from sim_node.executors import check_executor, create_executor, DEFAULT_EXECUTOR, EXECUTORS

_TYPE_NAMES = {
    Parameter.Type.BOOL: 'a bool', Parameter.Type.INTEGER: 'an integer',
    Parameter.Type.DOUBLE: 'a double (write 8.0, not 8)', Parameter.Type.STRING: 'a string',
    Parameter.Type.BYTE_ARRAY: 'a byte array', Parameter.Type.BOOL_ARRAY: 'a list of bools',
    Parameter.Type.INTEGER_ARRAY: 'a non-empty list of integers',
    Parameter.Type.DOUBLE_ARRAY: 'a list of doubles', Parameter.Type.STRING_ARRAY:
    'a list of strings',
}

# Logged once the node is built and its executor spins; uhlm-graph waits for it in each node's
# log before it trusts the graph's endpoints (uhlm_ros.graph.supervision.NodeProcesses).
RUNNING_LINE = 'running (SIGINT or SIGTERM stops it cleanly)'


def declare(node, name, default, descriptor):
    """``node.declare_parameter`` with a one-line ValueError for a refused start-up value."""
    expected = Parameter.Type.from_parameter_value(default)
    wrong_type = ValueError('parameter %s must be %s'
                            % (name, _TYPE_NAMES.get(expected, expected)))
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        raise wrong_type from None
    except InvalidParameterValueException:
        ranges = list(descriptor.integer_range) + list(descriptor.floating_point_range)
        given = getattr(node, '_parameter_overrides', {}).get(name)   # what -p gave
        where = ' [%g, %g]' % (ranges[0].from_value, ranges[0].to_value) if ranges else ''
        raise ValueError('parameter %s out of range%s%s' % (
            name, where, ', got %r' % given.value if given is not None else '')) from None
    if value is None and default is not None:     # e.g. -p hidden:=[] (an untyped empty list)
        raise wrong_type
    return value


def one_line(exc, limit=200):
    """``Type: first line of the message`` of an exception, at most ``limit`` characters."""
    text = str(exc).strip().splitlines()
    text = '%s: %s' % (type(exc).__name__, text[0] if text else '')
    return text if len(text) <= limit else text[:limit - 3] + '...'


def guarded(node, callback, what, safe=None, default=None):
    """``callback`` wrapped so that no exception leaves it (the node boundary).

    An exception is logged (one line, throttled to one per 5 s per callback), ``safe()`` is run
    (the safe action: the controller stops the robot) and ``default`` (or ``default(*args)`` if
    callable: a service's response) is returned, so the executor and the node go on.
    """
    logger = node.get_logger()

    def wrapper(*args):
        try:
            return callback(*args)
        except Exception as exc:        # noqa: B902 - the boundary: nothing may escape
            node.callback_errors = getattr(node, 'callback_errors', 0) + 1   # for the fuzz suite
            logger.error('%s failed (%s); %s' % (
                what, one_line(exc), 'safe action taken' if safe else 'input ignored'),
                throttle_duration_sec=5.0)
            if safe is not None:
                try:
                    safe()
                except Exception:       # noqa: B902 - the safe action must not kill either
                    pass
            return default(*args) if callable(default) else default

    wrapper.__name__ = getattr(callback, '__name__', 'callback')
    return wrapper


def help_text(name, parameters, doc=''):
    """The --help page: usage, the node's one-line summary and its parameter table."""
    lines = ['usage: ros2 run uhlm_ros %s [--help] [--executor events|single] '
             '[--ros-args -p NAME:=VALUE ...]' % name, '']
    if doc:
        lines += [doc.strip().split('\n\n')[0], '']
    lines += ['--executor: rclpy\'s C++ EventsExecutor (events, the default) or the pure-Python '
              'SingleThreadedExecutor (single).', '']
    lines.append('parameters (NAME  TYPE  DEFAULT  description):')
    for pname, default, description in parameters:
        kind = Parameter.Type.from_parameter_value(default).name.lower()
        lines.append('  %-22s %-13s %-14s %s' % (pname, kind, repr(default), description))
    lines += ['', 'Topics, services and QoS: msg_docs/%s.md.' % name]
    return '\n'.join(lines)


def _user_args(args):
    argv = list(sys.argv[1:] if args is None else args)
    return argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv


def _executor_arg(args):
    """The value of ``--executor KIND`` (or ``--executor=KIND``) among the node's own
    arguments (those before ``--ros-args``), DEFAULT_EXECUTOR if none; ValueError if bad."""
    argv = _user_args(args)
    kind = DEFAULT_EXECUTOR
    for i, a in enumerate(argv):
        if a == '--executor':
            if i + 1 >= len(argv):
                raise ValueError('--executor needs a value: one of %s' % '|'.join(EXECUTORS))
            kind = argv[i + 1]
        elif a.startswith('--executor='):
            kind = a.split('=', 1)[1]
    return check_executor(kind)


def run_node(make_node, name, args=None, before_destroy=None, parameters=(), doc=''):
    """Build the node with ``make_node()``, spin it until SIGINT/SIGTERM, clean up, exit.

    ``parameters``: (name, default, description) rows for ``--help``.
    """
    if any(a in ('-h', '--help') for a in _user_args(args)):
        try:
            print(help_text(name, parameters, doc), flush=True)
        except BrokenPipeError:     # `... --help | head`
            pass
        sys.exit(0)
    try:
        kind = _executor_arg(args)
    except ValueError as exc:
        print('[%s] cannot start: %s' % (name, exc), file=sys.stderr, flush=True)
        sys.exit(2)
    stop = threading.Event()
    node = executor = wake = None

    def on_signal(signum, frame):
        if not stop.is_set():
            # The last resort, in C (it needs no GIL): a process still alive STOP_DEADLINE_S
            # after the first signal prints every thread's stack into its log and exits 1,
            # before uhlm-graph's grace (10 s) runs out and it has to SIGKILL a silent process.
            faulthandler.dump_traceback_later(STOP_DEADLINE_S, exit=True)
        stop.set()
        if wake is not None:
            wake()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # A crash in C (rcl, Fast DDS) leaves the Python stacks in the node's log, not just an exit
    # code of -11 (uhlm-graph's logs/NODE.log; stderr on a terminal); `kill -USR1 PID` prints
    # the stacks of a node that seems hung, and it runs on.
    faulthandler.enable()
    faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
    udp_localhost(os.environ)        # no /dev/shm segments, even under LOCALHOST (dds_env)
    try:
        _init_quietly(args)
    except Exception as exc:       # bad --ros-args: rcl's reason in one line
        print('[%s] cannot start: %s' % (name, str(exc).strip().splitlines()[0]),
              file=sys.stderr, flush=True)
        sys.exit(2)
    code = 0
    try:
        try:
            node = make_node()
        except (ValueError, ParameterException) as exc:
            print('[%s] cannot start: %s' % (name, exc), file=sys.stderr, flush=True)
            code = 2
            return
        executor = create_executor(kind)
        executor.add_node(node)
        wake = executor.wake
        failure = []
        worker = threading.Thread(target=_profiled(_spin, name),
                                  args=(executor, stop, failure, node.get_logger()),
                                  name='%s-executor' % name, daemon=True)
        worker.start()
        if stop.is_set():          # a signal came while the node was being built
            wake()
        node.get_logger().info(RUNNING_LINE)
        # With a timeout: Python runs signal handlers in the main thread only, and a blocking
        # join() is not woken when the kernel delivers the signal to another thread (a DDS
        # thread), which left a node hung after SIGINT (test_nodes_signal_thread.py).
        while worker.is_alive():
            worker.join(0.2)
            if stop.is_set():
                # Stopping: the executor gets EXECUTOR_STOP_S to come back from its callback.
                # One that does not (a callback stuck in rclpy or DDS) must not keep the node
                # from saving and exiting: its stack goes into the log, and the node stops
                # without it (the thread is a daemon).
                worker.join(EXECUTOR_STOP_S)
                if worker.is_alive():
                    print('[%s] the executor did not stop within %.0f s of the signal; '
                          'stopping without it. Its stack:' % (name, EXECUTOR_STOP_S),
                          file=sys.stderr, flush=True)
                    faulthandler.dump_traceback(all_threads=True)
                    sys.stderr.flush()
                break
        if failure:
            print('[%s] stopped by an unexpected error:\n%s' % (name, failure[0]),
                  file=sys.stderr, flush=True)
            code = 1
    finally:
        if node is not None:
            if before_destroy is not None and code != 2:
                before_destroy(node)
            # rclpy's destroy_node very rarely blocks for good (seen in 2 of 80 graph
            # shutdowns, inside Node.destroy_node -> destroy_when_not_in_use). The state is
            # saved by now, so a watchdog ends such a process after TEARDOWN_S with one line.
            watchdog = threading.Timer(TEARDOWN_S, _teardown_hung, args=(name, code))
            watchdog.daemon = True
            watchdog.start()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            gc.collect()            # drop a suspended wait generator that may hold handles
            node.destroy_node()
        rclpy.try_shutdown()
        if node is not None:
            # The DDS participant is deleted here (rcl_context_fini), not left to the garbage
            # collector: its goodbye tells the other processes at once that the node is gone.
            # With the finalisation skipped below, it would stay in their graph until its
            # lease ran out, and a graph started next on this domain would take it for a twin.
            rclpy.utilities.get_default_context().destroy()
            watchdog.cancel()
            # Everything is saved and torn down. The interpreter's own finalisation, which
            # garbage-collects rclpy's C++ handles after rcl shut down, is where Python ROS
            # nodes have been seen to exit with -11 now and then (one of several hundred
            # graph stops in CI; ros2/rclpy#178 is the same class of crash), so it is skipped.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        if code:
            sys.exit(code)


def _init_quietly(args):
    """``rclpy.init`` with what rcl writes to stderr meanwhile held back, and kept only if it
    succeeds: on refused --ros-args (``-p x:={a: 1}``) rcl logs its own ``[ERROR] [rcl]: Failed
    to parse global arguments`` before raising, and the refusal must stay one line."""
    import tempfile
    sys.stderr.flush()
    with tempfile.TemporaryFile() as held:      # a file, not a pipe: it cannot fill up
        saved = os.dup(2)
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        text = held.read()
    if text:
        os.write(2, text)


TEARDOWN_S = 5.0
EXECUTOR_STOP_S = 3.0      # after a signal: the executor's time to leave its callback
STOP_DEADLINE_S = 9.0      # after a signal: the whole stop, or stacks and exit 1 (in C)


def _teardown_hung(name, code):
    print('[%s] DDS teardown did not finish within %.0f s; exiting without it (state saved)'
          % (name, TEARDOWN_S), file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(code)


def _harden_time_source():
    """Make rclpy's /clock callback drop a clock it cannot represent instead of raising.

    rclpy's TimeSource.clock_callback raises ValueError inside spin on ``sec < 0`` (Time refuses
    negative times), which killed the learning nodes under ``use_sim_time``. The patched
    callback drops such a message (the clock keeps its last value) and logs once per 5 s. It is
    installed on the class at import, before any node subscribes to /clock.
    """
    from rclpy.time_source import TimeSource
    original = TimeSource.clock_callback
    if getattr(original, 'uhlm_hardened', False):
        return
    last_log = [-math.inf]

    def clock_callback(self, msg):
        try:
            return original(self, msg)
        except (ValueError, OverflowError) as exc:
            now = time.monotonic()
            if now - last_log[0] >= 5.0:
                last_log[0] = now
                print('[uhlm_ros] dropped a /clock message rclpy cannot represent (%s)'
                      % one_line(exc), file=sys.stderr, flush=True)

    clock_callback.uhlm_hardened = True
    TimeSource.clock_callback = clock_callback


_harden_time_source()

MAX_SPIN_ERRORS = 1000     # consecutive failing wake-ups before the process gives up


PROFILE_ENV = 'UHLM_PROFILE_DIR'


def _profiled(spin, name):
    """``spin`` under cProfile when UHLM_PROFILE_DIR is set: the executor thread (every callback
    of the node) is profiled and its stats written to DIR/NAME.prof when it stops (before the
    node's teardown; read them with ``python -m pstats``). A developer's tool, off by default."""
    folder = os.environ.get(PROFILE_ENV)
    if not folder:
        return spin

    def run(*args):
        import cProfile
        profiler = cProfile.Profile()
        profiler.enable()
        try:
            spin(*args)
        finally:
            profiler.disable()
            os.makedirs(folder, exist_ok=True)
            profiler.dump_stats(os.path.join(folder, '%s.prof' % name))
    return run


def _spin(executor, stop, failure, logger=None):
    """Spin until ``stop``; an exception out of one wake-up is logged and the loop goes on.

    Our callbacks are wrapped by :func:`guarded`; what still arrives here comes from rclpy's own
    callbacks, e.g. the time source raising ValueError on a /clock with ``sec = -1``: that
    message is dropped (the clock keeps its last value) and the node runs on. Only
    MAX_SPIN_ERRORS failures in a row (a broken executor) stop the process, with exit 1.
    """
    errors = 0
    last_log = -math.inf
    while not stop.is_set():
        try:
            executor.spin_once()
            errors = 0
        except ExternalShutdownException:
            return
        except Exception as exc:    # noqa: B902 - the boundary of rclpy's own callbacks
            errors += 1
            if errors >= MAX_SPIN_ERRORS:
                failure.append(traceback.format_exc())
                stop.set()
                return
            now = time.monotonic()
            if logger is not None and now - last_log >= 5.0:
                last_log = now
                logger.error('a message was dropped: %s (rclpy callback)' % one_line(exc))
