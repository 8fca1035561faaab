"""Process supervision for uhlm-graph: the layout of the graph (namespace, remappings, the names
every endpoint resolves to), the children's environment, and the node processes themselves.

Each node runs in its own process, started exactly as ``ros2 run uhlm_ros <node>`` starts it
(``<prefix>/lib/uhlm_ros/<node> --ros-args --params-file <run>/params.yaml [-r ...]``).
"""
import os
import re
import signal
import subprocess
import sys
import time

from sim_node.dds_env import udp_localhost

NODES = ('sim_node', 'critic_node', 'controller_node')
# (node, topic as the node names it, role): the endpoints the loop needs before it starts.
LOOP = (
    ('sim_node', 'scan', 'pub'), ('critic_node', 'scan', 'sub'),
    ('controller_node', 'scan', 'sub'),
    ('sim_node', 'odom', 'pub'), ('critic_node', 'odom', 'sub'),
    ('controller_node', 'odom', 'sub'),
    ('sim_node', 'current_goal', 'pub'), ('critic_node', 'current_goal', 'sub'),
    ('controller_node', 'current_goal', 'sub'),
    ('controller_node', 'cmd_vel', 'pub'), ('sim_node', 'cmd_vel', 'sub'),
    ('critic_node', 'award', 'pub'), ('controller_node', 'award', 'sub'),
    ('sim_node', '/clock', 'pub'), ('critic_node', '/clock', 'sub'),
    ('controller_node', '/clock', 'sub'),
    ('sim_node', 'episode', 'pub'), ('controller_node', 'uhlm/steps', 'pub'),
)
_NAMESPACE = re.compile(r'^(/[A-Za-z_][A-Za-z0-9_]*)+$')
# The sim's topics of one robot: in a world of several, prefixed with the robot's name
# (sim_node.node), so a robot's critic and controller find them in its namespace unchanged.
ROBOT_TOPICS = ('scan', 'odom', 'cmd_vel', 'current_goal', 'goal_pose', 'episode', 'collision')
# The nodes --respawn restarts. Not the sim: a new sim process starts at episode 0 of its world
# at sim time 0, so its stamps would go back under every record kept so far (the monitor files
# steps under episodes by stamp): a dead sim ends the run.
RESPAWNABLE = ('critic_node', 'controller_node')
# The line a restarted node's log gets before the new process's output.
RESTART_LINE = '[uhlm-graph] restarting %s (its process exited with code %s): restart %d of %d'


def respawn_decision(name, code, restarts, limit):
    """'' when node ``name``, whose process exited with ``code`` after ``restarts`` restarts,
    is to be restarted under ``--respawn limit``; else the reason the run stops."""
    reason = '%s exited with code %s' % (name, code)
    if limit <= 0:
        return reason
    if name.rsplit('/', 1)[-1] not in RESPAWNABLE:
        return '%s (the sim is not restarted: a new sim starts at episode 0 at sim time 0, ' \
            'under the records kept so far)' % reason
    if restarts >= limit:
        return '%s after %d restart%s (--respawn %d)' % (
            reason, restarts, '' if restarts == 1 else 's', limit)
    return ''


def _expand(name, namespace, node):
    """A topic or service name as ROS expands it for ``node`` in ``namespace``."""
    base = namespace.rstrip('/')
    if name.startswith('/'):
        return name
    if name.startswith('~'):
        return '%s/%s%s' % (base, node, name[1:])
    return '%s/%s' % (base, name)


class GraphLayout:
    """Where the graph lives: a namespace and per-node remapping rules, and what they make of
    every name. ``remaps``: 'NODE:FROM:=TO' (one node) or 'FROM:=TO' (every node).

    ``robot``: the layout of one robot of a world of several: the sim stays in ``namespace``
    and publishes that robot's topics under its name (``robot1/scan``); the robot's critic and
    controller run in ``namespace/robot1``, where those topics are their own ``scan``. One sim
    serves every robot's layout.
    """

    def __init__(self, namespace='', remaps=(), robot=''):
        namespace = namespace.strip()
        if namespace and not namespace.startswith('/'):
            namespace = '/' + namespace
        namespace = namespace.rstrip('/')
        if namespace and not _NAMESPACE.match(namespace):
            raise ValueError('--namespace %r is not a valid ROS namespace (e.g. /robot1)'
                             % namespace)
        self.namespace = namespace
        self.robot = robot
        self.robot_namespace = '%s/%s' % (namespace, robot) if robot else namespace
        self.rules = {name: [] for name in NODES}
        if namespace:
            # One domain has one /clock; two namespaced sims each keep their own time.
            for name in NODES:
                self.rules[name].append(('/clock', namespace + '/clock'))
        for text in remaps:
            head, _, rest = text.partition(':')
            nodes, rule = ((head,), rest) if head in NODES else (NODES, text)
            if ':=' not in rule or rule.startswith(':=') or rule.endswith(':='):
                raise ValueError('--remap %r is not [NODE:]FROM:=TO' % text)
            src, dst = rule.split(':=', 1)
            for name in nodes:
                # Command-line rules come first in ROS; ours (the clock) after them.
                self.rules[name].insert(0, (src, dst))

    def node_namespace(self, node):
        """The namespace ``node`` runs in: the sim in the graph's, a robot's nodes in the
        robot's."""
        return self.namespace if node == 'sim_node' else self.robot_namespace

    def resolve(self, node, name):
        """The fully qualified name ``node`` ends up using for ``name``."""
        if self.robot and node == 'sim_node' and name in ROBOT_TOPICS:
            name = '%s/%s' % (self.robot, name)
        ns = self.node_namespace(node)
        full = _expand(name, ns, node)
        for src, dst in self.rules[node]:
            if _expand(src, ns, node) == full:
                return _expand(dst, ns, node)
        return full

    def node_name(self, node):
        """Fully qualified node name, e.g. /robot1/sim_node."""
        return '%s/%s' % (self.node_namespace(node), node)

    def key(self, node):
        """The node's name in the run (its process and log): ``robot1/controller_node`` for a
        robot's node in a world of several, else the node's name."""
        return node if node == 'sim_node' or not self.robot else '%s/%s' % (self.robot, node)

    def params_key(self, node):
        """The node's key in the params file (fully qualified under a namespace)."""
        return self.node_name(node) if self.node_namespace(node) else node

    def ros_args(self, node):
        """The --ros-args rules that put ``node`` where this layout says."""
        args = []
        if self.node_namespace(node):
            args += ['-r', '__ns:=' + self.node_namespace(node)]
        for src, dst in self.rules[node]:
            args += ['-r', '%s:=%s' % (src, dst)]
        return args

    def expected(self):
        """{resolved topic: [publishers, subscribers]} the loop needs."""
        need = {}
        for node, topic, role in LOOP:
            counts = need.setdefault(self.resolve(node, topic), [0, 0])
            counts[0 if role == 'pub' else 1] += 1
        return need


def stop_process(proc, timeout=20.0):
    """SIGTERM a child process and wait up to ``timeout`` s; SIGKILL it if it does not stop."""
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def choose_domain_id(domain_id=None):
    """The given id, else $ROS_DOMAIN_ID, else one derived from the pid and the time."""
    if domain_id is not None:
        return domain_id
    if os.environ.get('ROS_DOMAIN_ID', '').strip():
        return int(os.environ['ROS_DOMAIN_ID'])
    return 1 + (os.getpid() * 7919 + int(time.time())) % 100


def node_environment(domain_id):
    """The children's environment: ours (with the wheels' LD_LIBRARY_PATH) plus isolation."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
    udp_localhost(env)      # LOCALHOST alone would map /dev/shm: see sim_node.dds_env
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    env['PYTHONUNBUFFERED'] = '1'
    # A sourced workspace (colcon) comes first, as for `ros2 run`; our own prefix (pip) last.
    prefixes = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        env['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes + [sys.prefix])
    return env


def executable(name, env):
    """<prefix>/lib/uhlm_ros/<name>, found through the ament index like `ros2 run` does.

    The lookup the graph starts its nodes with: the first prefix of env's AMENT_PREFIX_PATH
    (node_environment: the sourced one, then sys.prefix) that indexes uhlm_ros. That is
    <ws>/install/uhlm_ros after colcon build, <venv> after a pip install.
    """
    # ament_index_python's get_package_prefix, on env's path instead of os.environ's.
    for prefix in env['AMENT_PREFIX_PATH'].split(os.pathsep):
        marker = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                              'uhlm_ros')
        if prefix and os.path.isfile(marker):
            path = os.path.join(prefix, 'lib', 'uhlm_ros', name)
            if not os.access(path, os.X_OK):
                raise FileNotFoundError('%s is missing: is uhlm_ros installed (make install)?'
                                        % path)
            return path
    raise FileNotFoundError('uhlm_ros is in no prefix of AMENT_PREFIX_PATH=%s (make install)'
                            % env['AMENT_PREFIX_PATH'])


def shm_entries():
    """Fast DDS shared-memory files in /dev/shm (none are expected: UDPv4 only, dds_env)."""
    try:
        return {n for n in os.listdir('/dev/shm') if 'fastrtps' in n or 'fastdds' in n}
    except OSError:
        return set()


def shm_open_by(pids):
    """The /dev/shm files the processes ``pids`` hold open (Fast DDS's segments and locks)."""
    found = set()
    for pid in pids:
        try:
            fds = os.listdir('/proc/%d/fd' % pid)
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink('/proc/%d/fd/%s' % (pid, fd))
            except OSError:
                continue
            if target.startswith('/dev/shm/'):
                found.add(target[len('/dev/shm/'):])
    return found


def processes_mentioning(text):
    """[(pid, command line)] of every process whose command line contains ``text`` (e.g. a run's
    params.yaml: the nodes of that run), read from /proc."""
    found = []
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open('/proc/%s/cmdline' % pid, 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if text in cmd:
            found.append((pid, cmd))
    return found


def process_cpu_seconds(pid):
    """CPU seconds (user + system) process ``pid`` has used, from /proc/PID/stat."""
    with open('/proc/%d/stat' % pid) as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class NodeProcesses:
    """The node processes of one run: start, watch, stop (no orphans)."""

    def __init__(self, out_dir, params_file, env, layout=None, executor=None):
        self.out_dir = out_dir
        self.logs = {}
        self.procs = {}
        self.params_file = params_file
        self.env = env
        # One layout, or one per robot of a world of several (one sim serves them all).
        layouts = layout if isinstance(layout, (list, tuple)) else [layout]
        layouts = [lay if lay is not None else GraphLayout() for lay in layouts]
        self.layout = layouts[0]
        self.executor = executor        # each node's --executor (None: the node's default)
        # Each process by its key (GraphLayout.key): the sim, then each robot's critic and
        # controller.
        self.nodes = {'sim_node': ('sim_node', layouts[0])}
        for lay in layouts:
            for node in NODES[1:]:
                self.nodes[lay.key(node)] = (node, lay)
        self.restarts = {name: 0 for name in self.nodes}
        self.restarted_at = {}          # node: time.monotonic() of its last restart
        self._log_from = {}             # node: where its current process's output begins

    def command(self, name):
        node, layout = self.nodes[name]
        return ([executable(node, self.env)]
                + (['--executor', self.executor] if self.executor else [])
                + ['--ros-args', '--params-file', self.params_file]
                + layout.ros_args(node))

    def start(self):
        for name in self.nodes:
            log_path = os.path.join(self.out_dir, 'logs', name + '.log')
            os.makedirs(os.path.dirname(log_path), exist_ok=True)
            self.logs[name] = (open(log_path, 'w'), log_path)
            self._spawn(name)

    def _spawn(self, name):
        log, _ = self.logs[name]
        log.flush()
        self._log_from[name] = os.path.getsize(self.logs[name][1])
        # Own session: a Ctrl-C in the terminal reaches uhlm-graph only; it stops these.
        self.procs[name] = subprocess.Popen(self.command(name), stdout=log,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            env=self.env, start_new_session=True)

    def restart(self, name, limit):
        """Start node ``name`` again, exactly as before (command, parameters file,
        environment, namespace and remappings); its log goes on, after a line saying so."""
        old = self.procs[name]
        old.wait()
        self.restarts[name] += 1
        log, path = self.logs[name]
        log.close()
        log = open(path, 'a')
        log.write('\n' + RESTART_LINE % (name, old.returncode, self.restarts[name], limit)
                  + '\n')
        self.logs[name] = (log, path)
        self.restarted_at[name] = time.monotonic()
        self._spawn(name)

    def restarted_within(self, seconds):
        """The nodes restarted less than ``seconds`` ago."""
        now = time.monotonic()
        return [n for n, t in self.restarted_at.items() if now - t < seconds]

    def _starting(self):
        """The nodes whose log does not yet say they run (sim_node.run.RUNNING_LINE)."""
        from sim_node.run import RUNNING_LINE
        out = []
        for name in self.procs:
            log, path = self.logs[name]
            log.flush()
            try:
                with open(path, 'rb') as f:
                    f.seek(self._log_from.get(name, 0))     # this process's output only
                    said = RUNNING_LINE.encode() in f.read()
            except OSError:
                said = False
            if not said:
                out.append(name)
        return out

    def not_running(self):
        """'NODE: ...' for each node whose process started but whose node does not run yet."""
        return ['%s: process started, node not running yet' % name for name in self._starting()]

    def cpu_seconds(self):
        """{node: CPU seconds (user + system) its process has used so far}, read from /proc
        (nodes whose process is gone or unreadable are left out)."""
        out = {}
        for name, proc in self.procs.items():
            try:
                out[name] = process_cpu_seconds(proc.pid)
            except (OSError, IndexError, ValueError):
                continue
        return out

    def pids(self):
        return [proc.pid for proc in self.procs.values() if proc.poll() is None]

    def dead(self):
        """(name, return code) of a node that exited, or None."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return name, proc.returncode
        return None

    def warnings(self, limit=10):
        """{node: [its first ``limit`` WARN and ERROR log lines]} for each node that logged
        any (a lockstep run that logged none kept step for step with the headless runner)."""
        found = {}
        for name, (log, path) in self.logs.items():
            if not log.closed:
                log.flush()
            try:
                with open(path, errors='replace') as f:
                    lines = [ln.rstrip('\n') for ln in f
                             if ln.startswith(('[WARN]', '[ERROR]', '[FATAL]'))]
            except OSError:
                continue
            if lines:
                found[name] = lines[:limit] + (['... %d more' % (len(lines) - limit)]
                                               if len(lines) > limit else [])
        return found

    def tail(self, name, lines=25):
        log, path = self.logs[name]
        log.flush()
        with open(path, errors='replace') as f:
            return ''.join(f.readlines()[-lines:])

    def stop(self, grace=10.0, startup=15.0):
        """SIGINT every node (the controller saves its model), then TERM, then KILL.

        A node still starting (its log does not yet say it runs) is given up to ``startup`` s
        to get there first: a signal in the middle of its imports would end it with Python's
        KeyboardInterrupt traceback (or a fatal error inside site) instead of its clean stop.
        """
        deadline = time.monotonic() + startup
        while time.monotonic() < deadline and any(
                self.procs[n].poll() is None for n in self._starting()):
            time.sleep(0.05)
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for proc in alive:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for proc in alive:
                try:
                    proc.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for log, _ in self.logs.values():
            log.close()
        return {name: proc.returncode for name, proc in self.procs.items()}
