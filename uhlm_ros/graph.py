"""uhlm-graph: start the whole ROS 2 graph (sim, critic, controller), run episodes, write a run.

Each node runs in its own process, started exactly as ``ros2 run uhlm_ros <node>`` starts it
(``<prefix>/lib/uhlm_ros/<node> --ros-args --params-file <run>/params.yaml``). This process adds
a small monitor node that waits until every topic of the loop has its publishers and
subscribers, un-pauses the sim, follows /episode, /uhlm/steps and /award, and at the end writes
the run folder (see :mod:`uhlm_ros.experiments.runlog`). Ctrl-C stops every process cleanly.
"""
import argparse
import bisect
import datetime
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import yaml

from uhlm_ros.experiments.runlog import RunRecorder
from uhlm_ros.navigation.learners import LEARNERS

NODES = ('sim_node', 'critic_node', 'controller_node')
END_EVENTS = ('goal', 'timeout', 'collision', 'aborted')
# topic -> (publishers, subscribers) that must be seen before the first episode starts
READY = {
    '/scan': (1, 2), '/odom': (1, 2), '/goal_pose': (1, 2), '/cmd_vel': (1, 1),
    '/award': (1, 2), '/episode': (1, 1), '/uhlm/steps': (1, 1), '/clock': (1, 2),
}


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog='uhlm-graph', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--world', default='one_obstacle',
                   help='shipped world name (sim_node/worlds) or path to a world YAML file')
    p.add_argument('--episodes', type=int, default=10, help='episodes to run')
    p.add_argument('--seed', type=int, default=0,
                   help='seed of the world (start jitter, noise) and of the controller')
    p.add_argument('--learner', default='mlp_art_rl', choices=LEARNERS,
                   help='what acts in the model zone')
    p.add_argument('--load-model', metavar='NPZ',
                   help='start from this learned state (copied into the run; never modified)')
    p.add_argument('--save-model', metavar='NPZ',
                   help='also copy the learned state here at the end (the run folder always '
                        'holds model.npz)')
    p.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                   help='lockstep: reproducible, as fast as the graph allows; realtime: steady '
                        'timer at --rtf times real time')
    p.add_argument('--rtf', type=float, default=10.0, help='real-time factor (realtime mode)')
    p.add_argument('--out', metavar='DIR',
                   help='run folder (default runs/<world>-<learner>-<date-time>)')
    p.add_argument('--overwrite', action='store_true',
                   help='reuse a run folder that is not empty (its old files are removed)')
    p.add_argument('--set', dest='overrides', action='append', default=[],
                   metavar='NODE.PARAM=VALUE',
                   help='parameter override, e.g. controller_node.epsilon=0.1 or '
                        'sim_node.noise_std=0.01 (value read as YAML); repeatable')
    p.add_argument('--remap', action='append', default=[], metavar='NODE:FROM:=TO',
                   help='topic remapping for one node, e.g. sim_node:/scan:=/scan_raw')
    p.add_argument('--domain-id', type=int,
                   help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID if set, else an isolated one)')
    p.add_argument('--timeout', type=float, default=900.0,
                   help='wall seconds for the whole run before giving up')
    p.add_argument('--startup-timeout', type=float, default=60.0,
                   help='wall seconds for the nodes to start and connect')
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error('--episodes must be >= 1')
    if args.rtf <= 0 or not math.isfinite(args.rtf):
        p.error('--rtf must be > 0')
    if args.load_model and not os.path.isfile(args.load_model):
        p.error('--load-model %s: no such file' % args.load_model)
    return args


def parse_override(text):
    """'node.param=value' -> (node, param, value); ValueError with the reason."""
    if '=' not in text or '.' not in text.split('=', 1)[0]:
        raise ValueError('override %r is not NODE.PARAM=VALUE' % text)
    lhs, raw = text.split('=', 1)
    node, param = lhs.split('.', 1)
    if node not in NODES:
        raise ValueError('override %r: node must be one of %s' % (text, ', '.join(NODES)))
    return node, param, yaml.safe_load(raw)


def build_params(args, model_file):
    """The params file content (ROS params-file format) for this run."""
    params = {
        'sim_node': {'world': args.world, 'seed': args.seed, 'mode': args.mode,
                     'real_time_factor': float(args.rtf), 'paused': True,
                     'max_episodes': args.episodes},
        'critic_node': {'use_sim_time': True},
        'controller_node': {'use_sim_time': True, 'learner': args.learner, 'seed': args.seed,
                            'model_file': model_file},
    }
    for text in args.overrides:
        node, param, value = parse_override(text)
        params[node][param] = value
    # The controller's turn timing follows the sim's control period and angular limit.
    for shared in ('control_period', 'max_angular'):
        if shared in params['sim_node']:
            params['controller_node'].setdefault(shared, float(params['sim_node'][shared]))
    return {node: {'ros__parameters': values} for node, values in params.items()}


def choose_domain_id(args):
    if args.domain_id is not None:
        return args.domain_id
    if os.environ.get('ROS_DOMAIN_ID', '').strip():
        return int(os.environ['ROS_DOMAIN_ID'])
    return 1 + (os.getpid() * 7919 + int(time.time())) % 100


def node_environment(domain_id):
    """The children's environment: ours (with the wheels' LD_LIBRARY_PATH) plus isolation."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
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


class NodeProcesses:
    """The node processes of one run: start, watch, stop (no orphans)."""

    def __init__(self, out_dir, params_file, env, remaps=()):
        self.out_dir = out_dir
        self.logs = {}
        self.procs = {}
        self.params_file = params_file
        self.env = env
        self.remaps = list(remaps)

    def start(self):
        os.makedirs(os.path.join(self.out_dir, 'logs'), exist_ok=True)
        for name in NODES:
            cmd = [executable(name, self.env), '--ros-args', '--params-file', self.params_file]
            for remap in self.remaps:
                node, rule = remap.split(':', 1)
                if node == name:
                    cmd += ['-r', rule]
            log_path = os.path.join(self.out_dir, 'logs', name + '.log')
            log = open(log_path, 'w')
            self.logs[name] = (log, log_path)
            self.procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL, env=self.env,
                                                start_new_session=True)

    def dead(self):
        """(name, return code) of a node that exited, or None."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return name, proc.returncode
        return None

    def tail(self, name, lines=25):
        log, path = self.logs[name]
        log.flush()
        with open(path, errors='replace') as f:
            return ''.join(f.readlines()[-lines:])

    def stop(self, grace=10.0):
        """SIGINT every node (the controller saves its model), then TERM, then KILL."""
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


class Monitor:
    """The graph's own node: readiness, progress and the run record (all rclpy inside)."""

    def __init__(self, domain_id):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, Vector3Stamped
        from std_srvs.srv import SetBool, Trigger

        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from uhlm_ros.nodes.common import LATCHED_1
        # Deep queues: the monitor must not lose a record while it prints or waits on a service.
        deep_latched = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('uhlm_graph', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.events, self.decisions, self.learned, self.awards = [], [], [], []
        self.goal = None
        n = self.node
        n.create_subscription(DiagnosticArray, '/episode', self._on_episode, deep_latched)
        n.create_subscription(DiagnosticArray, '/uhlm/steps', self._on_steps, deep_latched)
        n.create_subscription(Vector3Stamped, '/award', self._on_award, deep_latched)
        n.create_subscription(PoseStamped, '/goal_pose', self._on_goal, LATCHED_1)
        self.pause_client = n.create_client(SetBool, '/sim_node/set_paused')
        self.save_client = n.create_client(Trigger, '/controller_node/save_model')
        self.SetBool, self.Trigger = SetBool, Trigger

    def _on_episode(self, msg):
        from uhlm_ros.navigation.wire import stamp_key
        for status in msg.status:
            if status.name == 'episode':
                values = {kv.key: kv.value for kv in status.values}
                self.events.append((stamp_key(msg.header.stamp), status.message, values,
                                    time.monotonic()))

    def _on_steps(self, msg):
        from uhlm_ros.navigation.wire import stamp_key
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            key = stamp_key(msg.header.stamp)
            if status.name == 'uhlm/decision':
                self.decisions.append((key, values))
            elif status.name == 'uhlm/learned':
                self.learned.append((key, values))

    def _on_award(self, msg):
        from uhlm_ros.navigation.wire import stamp_key
        self.awards.append((stamp_key(msg.header.stamp), int(msg.vector.x)))

    def _on_goal(self, msg):
        self.goal = (msg.pose.position.x, msg.pose.position.y)

    def spin(self, seconds):
        """Wait up to ``seconds`` for work, then take everything that is ready."""
        self.executor.spin_once(timeout_sec=seconds)
        for _ in range(1000):
            before = len(self.decisions) + len(self.learned) + len(self.awards)
            self.executor.spin_once(timeout_sec=0.0)
            if len(self.decisions) + len(self.learned) + len(self.awards) == before:
                break

    def settle(self, keys, timeout=5.0):
        """Wait until the decision record of every observation in ``keys`` has arrived."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            have = {k for k, _ in self.decisions}
            if all(k in have for k in keys):
                break
            self.spin(0.05)
        self.spin(0.1)

    def missing(self):
        """What the loop still lacks: a list of 'topic: have/need' strings."""
        out = []
        for topic, (pubs, subs) in READY.items():
            have_p = self.node.count_publishers(topic)
            have_s = self.node.count_subscribers(topic)
            if have_p < pubs or have_s < subs:
                out.append('%s: %d/%d publishers, %d/%d subscribers'
                           % (topic, have_p, pubs, have_s, subs))
        if not self.pause_client.service_is_ready():
            out.append('/sim_node/set_paused: service not ready')
        if self.goal is None:
            out.append('/goal_pose: no goal received yet')
        return out

    def call(self, client, request, timeout=10.0):
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            self.spin(0.05)
        return future.result() if future.done() else None

    def set_paused(self, paused):
        return self.call(self.pause_client, self.SetBool.Request(data=paused))

    def save_model(self):
        return self.call(self.save_client, self.Trigger.Request(), timeout=20.0)

    def shutdown(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def record_run(monitor):
    """A RunRecorder filled from what the monitor heard (episodes assigned by start stamps)."""
    rec = RunRecorder()
    starts = sorted((key, int(v.get('episode', -1))) for key, ev, v, _ in monitor.events
                    if ev == 'start')
    start_keys = [k for k, _ in starts]
    start_wall = {int(v.get('episode', -1)): t for _, ev, v, t in monitor.events
                  if ev == 'start'}

    def episode_of(key):
        i = bisect.bisect_right(start_keys, key) - 1
        return starts[i][1] if i >= 0 else None

    # The sim discards the command answering an episode's last observation.
    terminal = {key for key, ev, _, _ in monitor.events if ev in END_EVENTS}
    counters = {}
    for key, v in sorted(monitor.decisions, key=lambda kv: kv[0]):
        episode = episode_of(key)
        if episode is None:
            continue
        step = counters.get(episode, 0)
        counters[episode] = step + 1
        pose = (float(v['x']), float(v['y']), float(v['yaw']))
        if key in terminal:
            rec.decision(key, episode, step, key * 1e-9, pose, 'terminal', -1, 0.0, 0.0,
                         int(v['clusters']), float(v['vigilance']))
        else:
            rec.decision(key, episode, step, key * 1e-9, pose, v['mode'], int(v['action']),
                         float(v['linear']), float(v['angular']), int(v['clusters']),
                         float(v['vigilance']))
    for key, value in monitor.awards:
        if key in rec.steps:
            rec.award(key, value)
    for key, v in monitor.learned:
        if key in rec.steps:
            rec.learned(key, float(v['x']), float(v['y']), v['created'] == 'True',
                        int(v['cluster_award']), v['branch'])
    clusters = 0
    for key, ev, v, wall in sorted(monitor.events, key=lambda e: e[0]):
        if ev not in END_EVENTS:
            continue
        episode = int(v.get('episode', -1))
        rows = rec.episode_rows(episode)
        if rows:
            clusters = max([clusters] + [int(r['clusters']) for r in rows if r['clusters'] != ''])
        learned_rows = [lv for lk, lv in monitor.learned if episode_of(lk) == episode]
        if learned_rows:
            clusters = max(clusters, max(int(lv['clusters']) for lv in learned_rows))
        rec.episode_end(episode, ev, int(v.get('steps', 0)), float(v.get('sim_time', 'nan')),
                        float(v.get('path_length', 'nan')), int(v.get('collisions', 0)),
                        monitor.goal or (math.nan, math.nan),
                        wall_time=wall - start_wall.get(episode, wall), clusters_total=clusters)
    return rec


def progress_line(done, total, last):
    width = 20
    filled = int(width * done / total)
    return '[%s%s] %d/%d  %s' % ('#' * filled, '.' * (width - filled), done, total, last)


def shm_entries():
    """Fast DDS shared-memory files in /dev/shm (none are expected: the nodes use UDPv4)."""
    try:
        return {n for n in os.listdir('/dev/shm') if 'fastrtps' in n or 'fastdds' in n}
    except OSError:
        return set()


def run(args):
    """Run the graph; return the process exit code."""
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    world_name = os.path.splitext(os.path.basename(args.world))[0]
    out_dir = os.path.abspath(args.out or os.path.join(
        'runs', '%s-%s-%s' % (world_name, args.learner, stamp)))
    if os.path.isdir(out_dir) and os.listdir(out_dir):
        if not args.overwrite:
            print('uhlm-graph: run folder %s is not empty (a model.npz there would be resumed '
                  'silently); pick another --out or pass --overwrite' % out_dir, file=sys.stderr)
            return 2
        shutil.rmtree(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    model_file = os.path.join(out_dir, 'model.npz')
    if args.load_model:
        shutil.copyfile(args.load_model, model_file)
    try:
        params = build_params(args, model_file)
    except ValueError as exc:
        print('uhlm-graph: %s' % exc, file=sys.stderr)
        return 2
    params_file = os.path.join(out_dir, 'params.yaml')
    with open(params_file, 'w') as f:
        yaml.safe_dump(params, f, sort_keys=True)

    from sim_node.world import load_world, WorldError
    try:
        spec = load_world(args.world)
    except WorldError as exc:
        print('uhlm-graph: %s' % exc, file=sys.stderr)
        return 2

    domain_id = choose_domain_id(args)
    env = node_environment(domain_id)
    for name in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTDDS_BUILTIN_TRANSPORTS'):
        os.environ[name] = env[name]        # the monitor node in this process too
    shm_before = shm_entries()
    procs = NodeProcesses(out_dir, params_file, env, args.remap)
    print('uhlm-graph: %s, %d episodes, learner %s, %s, ROS_DOMAIN_ID=%d\n  run folder: %s'
          % (spec.name, args.episodes, args.learner, args.mode, domain_id, out_dir),
          flush=True)
    wall0 = time.monotonic()
    monitor = None
    code = 0
    failure = ''
    try:
        procs.start()
        monitor = Monitor(domain_id)
        code, failure = _drive(args, monitor, procs)
    except KeyboardInterrupt:
        code, failure = 130, 'interrupted (Ctrl-C)'
    finally:
        saved = None
        if monitor is not None and procs.dead() is None:
            try:
                monitor.set_paused(True)
                saved = monitor.save_model()
            except KeyboardInterrupt:
                pass
        codes = procs.stop()
        if monitor is not None:
            rec = record_run(monitor)
            monitor.shutdown()
        else:
            rec = RunRecorder()
    if failure:
        print('\nuhlm-graph: %s' % failure, file=sys.stderr)
    leftover = sorted(shm_entries() - shm_before)
    orphans = [n for n, c in codes.items() if c is None]
    if args.save_model and os.path.exists(model_file):
        tmp = args.save_model + '.tmp'
        shutil.copyfile(model_file, tmp)
        os.replace(tmp, args.save_model)
    summary = rec.summary(
        world=spec.name, learner=args.learner, seed=args.seed, mode=args.mode,
        requested_episodes=args.episodes, ros_domain_id=domain_id,
        wall_time=time.monotonic() - wall0, exit_codes=codes, orphans=orphans,
        dev_shm_left=leftover, model_file=model_file if os.path.exists(model_file) else None,
        model_saved=bool(saved and saved.success), failure=failure or None,
        command=' '.join(sys.argv))
    rec.write(out_dir, spec=spec, summary=summary, plots=bool(rec.episodes))
    print_summary(rec, summary, out_dir)
    if orphans:
        print('uhlm-graph: processes did not stop: %s' % ', '.join(orphans), file=sys.stderr)
        code = code or 1
    return code


def _drive(args, monitor, procs):
    """Wait for the loop to connect, un-pause the sim and follow the episodes."""
    deadline = time.monotonic() + args.startup_timeout
    while monitor.missing():
        dead = procs.dead()
        if dead:
            return 1, '%s exited with code %s during start-up; its last lines:\n%s' % (
                dead[0], dead[1], procs.tail(dead[0]))
        if time.monotonic() > deadline:
            return 1, 'the graph did not connect within %.0f s: %s' % (
                args.startup_timeout, '; '.join(monitor.missing()))
        monitor.spin(0.1)
    monitor.spin(0.5)   # let the endpoints finish matching each other
    if monitor.set_paused(False) is None:
        return 1, 'the sim did not answer /sim_node/set_paused'
    deadline = time.monotonic() + args.timeout
    seen = 0
    tty = sys.stdout.isatty()
    while True:
        ends = [e for e in monitor.events if e[1] in END_EVENTS]
        while seen < len(ends):
            _, ev, v, _ = ends[seen]
            seen += 1
            line = progress_line(seen, args.episodes, 'episode %s: %s in %s steps' % (
                v.get('episode', '?'), ev, v.get('steps', '?')))
            print(('\r' + line) if tty else line, end='' if tty else '\n', flush=True)
        if seen >= args.episodes:
            if tty:
                print()
            monitor.settle([e[0] for e in ends])
            return 0, ''
        dead = procs.dead()
        if dead:
            return 1, '%s exited with code %s; its last lines:\n%s' % (
                dead[0], dead[1], procs.tail(dead[0]))
        if time.monotonic() > deadline:
            return 1, 'timed out after %.0f s with %d/%d episodes' % (
                args.timeout, seen, args.episodes)
        monitor.spin(0.1)


def print_summary(rec, summary, out_dir):
    print('\n%-8s %-9s %6s %9s %7s %10s %9s' % ('episode', 'outcome', 'steps', 'path (m)',
                                                'ratio', 'collisions', 'clusters'))
    for e in rec.episodes:
        print('%-8d %-9s %6d %9.2f %7.2f %10d %9d' % (
            e.episode, e.outcome, e.steps, e.path_length,
            e.path_ratio if math.isfinite(e.path_ratio) else float('nan'), e.collisions,
            e.clusters_total))
    rate = summary['success_rate']
    print('\nsuccess %d/%d (%s), %d clusters created, wall %.1f s' % (
        summary['successes'], summary['episodes'],
        '%.0f%%' % (100 * rate) if rate == rate else 'n/a', summary['clusters_created'],
        summary['wall_time']))
    print('run folder: %s' % out_dir)
    for name in ('trajectories.png', 'learning_curve.png', 'steps.csv', 'episodes.csv',
                 'summary.json', 'model.npz'):
        path = os.path.join(out_dir, name)
        if os.path.exists(path):
            print('  %s' % path)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    """Console script `uhlm-graph`."""
    args = parse_args(argv)
    # Ctrl-C reaches this process only (children run in their own sessions); we stop them.
    signal.signal(signal.SIGTERM, _interrupt)
    sys.exit(run(args))


if __name__ == '__main__':
    main()
