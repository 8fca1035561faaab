"""uhlm-graph: start the whole ROS 2 graph (sim, critic, controller), run episodes, write a run.

The nodes run in their own processes (:mod:`.supervision`); this process adds a monitor node
(:mod:`.monitor`) that waits until every endpoint of the loop is matched, un-pauses the sim,
follows the episodes and at the end writes the run folder (:mod:`uhlm_ros.runlog`). SIGINT or
SIGTERM stops the run cleanly: the model is saved, every process is stopped, the episodes so
far are written, and the exit code is 0.
"""
import argparse
import datetime
import json
import math
import os
import shutil
import signal
import sys
import time

import yaml

from sim_node.executors import DEFAULT_EXECUTOR, EXECUTORS
from uhlm_ros import learners
from uhlm_ros.graph.supervision import (choose_domain_id, GraphLayout, LOOP,
                                        node_environment, NodeProcesses, NODES,
                                        respawn_decision, shm_entries, shm_open_by)
from uhlm_ros.params import CRITIC_PARAMS, DEFAULT_LEARNER
from uhlm_ros.progress import progress
from uhlm_ros.runlog import jsonable, plot_fleet, RunRecorder


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog='uhlm-graph', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--world', default='one_obstacle',
                   help='shipped world name (sim_node/worlds) or path to a world YAML file')
    p.add_argument('--episodes', type=int, default=10, help='episodes to run')
    p.add_argument('--robots', type=int, default=0, metavar='N',
                   help='robots of a world with a robots: list (e.g. crossing) to run, each '
                        'with its own critic and controller in its namespace (/robot1, ...): '
                        'its first N; 0: every robot it lists')
    p.add_argument('--seed', type=int, default=0,
                   help='seed of the world (start jitter, noise) and of the controller')
    p.add_argument('--learner', default=DEFAULT_LEARNER, choices=learners.names(),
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
    p.add_argument('--namespace', default='', metavar='NS',
                   help='put the whole graph under this namespace, e.g. /robot1 (its /clock '
                        'becomes NS/clock, so two graphs can share a domain)')
    p.add_argument('--remap', action='append', default=[], metavar='[NODE:]FROM:=TO',
                   help='topic remapping for one node (sim_node:scan:=scan_raw) or, without '
                        'NODE:, for every node; repeatable')
    p.add_argument('--domain-id', type=int,
                   help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID if set, else an isolated one)')
    p.add_argument('--executor', default=DEFAULT_EXECUTOR, choices=EXECUTORS,
                   help="rclpy executor of every node and of the monitor: the C++ "
                        "EventsExecutor (events) or the SingleThreadedExecutor (single); "
                        "default %(default)s")
    p.add_argument('--no-bag', dest='bag', action='store_false',
                   help='do not record the run folder\'s run.mcap (every message of the '
                        'graph\'s topics and /tf, for Foxglove or ros2 bag)')
    p.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                   help='serve the graph\'s topics and /tf live over the Foxglove WebSocket '
                        'protocol on localhost:PORT (default port 8765; 0: any free port); '
                        'needs the optional extra [viz]')
    p.add_argument('--respawn', type=int, default=3, metavar='N',
                   help='restart a critic or controller process that dies mid-run, at most N '
                        'times per node, as ROS 2 launch\'s respawn=True (the controller '
                        'resumes from the run\'s model.npz; the episode under way ends as '
                        'aborted); 0: a dead node ends the run. A dead sim always does')
    p.add_argument('--timeout', type=float, default=900.0,
                   help='wall seconds for the whole run before giving up')
    p.add_argument('--startup-timeout', type=float, default=60.0,
                   help='wall seconds for the nodes to start and connect')
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error('--episodes must be >= 1')
    if args.robots < 0:
        p.error('--robots must be >= 0')
    if args.respawn < 0:
        p.error('--respawn must be >= 0')
    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        p.error('--foxglove PORT must be 0..65535')
    if args.rtf <= 0 or not math.isfinite(args.rtf):
        p.error('--rtf must be > 0')
    if args.load_model and not os.path.isfile(args.load_model):
        p.error('--load-model %s: no such file' % args.load_model)
    try:
        args.layout = GraphLayout(args.namespace, args.remap)
    except ValueError as exc:
        p.error(str(exc))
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


def build_params(args, model_file, layout=None, robots=None):
    """The params file content (ROS params-file format) for this run.

    ``robots``: one GraphLayout per robot of a world of several (then ``model_file`` is a
    pattern with ``{robot}``): each robot's critic and controller get their own entries, the
    controller of robot i the seed ``seed + i`` (as the headless runner seeds it) and its own
    model file.
    """
    layout = layout if layout is not None else GraphLayout()
    params = {
        'sim_node': {'world': args.world, 'seed': args.seed, 'mode': args.mode,
                     'real_time_factor': float(args.rtf), 'paused': True,
                     'max_episodes': args.episodes},
        # Every award component's parameter written out, so params.yaml records the
        # award the run was judged by, not only the overrides.
        'critic_node': dict({p.name: p.default for p in CRITIC_PARAMS}, use_sim_time=True),
        'controller_node': {'use_sim_time': True, 'learner': args.learner, 'seed': args.seed,
                            'model_file': model_file},
    }
    if robots:
        params['sim_node']['robots'] = len(robots)
    for text in args.overrides:
        node, param, value = parse_override(text)
        params[node][param] = value
    # Start-up gates, each on the node's own matched counts (the monitor sees only its own
    # side of a link): the sim's first observation goes out once scan and odom have both their
    # readers (critic, controller); the controller answers it once its award input has the
    # critic and uhlm/steps the monitor; the critic holds its first awards until award has the
    # controller and the monitor. Without them a link matching late on a loaded machine lost
    # the first observations, awards or records of the run.
    # The monitor's own readers of scan and odom (the bag's, the live view's) are matched
    # readers too: counted, so that the critic and the controller are both among them.
    monitor_reads = getattr(args, 'bag', True) or getattr(args, 'foxglove', None) is not None
    params['sim_node'].setdefault('startup_readers', 3 if monitor_reads else 2)
    params['controller_node'].setdefault('startup_wait', 2.0)
    params['critic_node'].setdefault('startup_wait', 2.0)
    if args.mode == 'lockstep':
        # The sim moves only on a command, so the stale-input stop is not needed; and a stop
        # sent while a slow (descheduled) sim steps would be taken for its next step's command:
        # a run once went 93 steps against the headless 75 that way on a loaded CI host.
        params['controller_node'].setdefault('input_timeout', 0.0)
        # Room for a loaded host in the loop's wall-clock waits (a wait that runs out costs
        # the parity with the headless runner; none is waited for when nothing stalls): the
        # award of the previous step up to 5 s (beyond the critic's startup_wait, which may
        # hold the first awards 2 s), a command up to 10 s (beyond that award wait). The nodes'
        # own defaults, 1 s and 2 s, are for nodes started by hand.
        params['controller_node'].setdefault('award_timeout', 5.0)
        params['sim_node'].setdefault('lockstep_timeout', 10.0)
    # The controller's turn timing follows the sim's control period and angular limit.
    for shared in ('control_period', 'max_angular'):
        if shared in params['sim_node']:
            params['controller_node'].setdefault(shared, float(params['sim_node'][shared]))
    if not robots:
        return {layout.params_key(node): {'ros__parameters': values}
                for node, values in params.items()}
    out = {layout.params_key('sim_node'): {'ros__parameters': params['sim_node']}}
    for i, lay in enumerate(robots):
        controller = dict(params['controller_node'],
                          model_file=model_file.format(robot=lay.robot))
        if not any(text.startswith('controller_node.seed=') for text in args.overrides):
            controller['seed'] = args.seed + i
        out[lay.params_key('critic_node')] = {'ros__parameters': dict(params['critic_node'])}
        out[lay.params_key('controller_node')] = {'ros__parameters': controller}
    return out


def robot_layouts(spec, args, layout):
    """One GraphLayout per robot to run ([] for a one-robot world: the graph's own layout), or
    ValueError when --robots asks for what the world does not have."""
    named = [r.name for r in spec.robots if r.name]
    n = args.robots or len(spec.robots)
    if not named:
        if n > 1:
            raise ValueError('--robots %d: world %s has one robot (robot: in its file); a '
                             'world with a robots: list, such as crossing, runs several'
                             % (n, spec.name))
        return []
    if n > len(named):
        raise ValueError('--robots %d: world %s lists %d robots' % (n, spec.name, len(named)))
    return [GraphLayout(layout.namespace, args.remap, robot=name) for name in named[:n]]


# How long the monitor listens for a graph already on the domain before starting the nodes
# (measured on one busy host: 0.02-2.7 s; it returns at the first sighting, so a free domain
# costs this once). What it misses, the twin check during the run catches (_drive).
STRANGER_DISCOVERY = 1.0
# The run folder's recording of the graph's topics (--no-bag: none).
BAG_FILE = 'run.mcap'


def busy_message(domain_id, names):
    return ('another graph runs on ROS_DOMAIN_ID %s: nodes named %s are already there (two '
            'graphs on one domain and namespace would count each other\'s episodes); pick a '
            'free --domain-id or a --namespace' % (domain_id, ', '.join(names)))


class _Stop:
    """SIGINT/SIGTERM: ask the monitor to stop waiting (no exception mid-call)."""

    def __init__(self):
        self.requested = False
        self.monitor = None

    def __call__(self, signum, frame):
        self.requested = True
        if self.monitor is not None:
            self.monitor.cancel()


def run(args, stop=None):
    """Run the graph; return the process exit code."""
    from uhlm_ros.graph.monitor import GraphMonitor
    stop = stop if stop is not None else _Stop()
    layout = getattr(args, 'layout', None) or GraphLayout(args.namespace, args.remap)
    if getattr(args, 'foxglove', None) is not None:
        from uhlm_ros.graph.foxglove import require, VizUnavailable
        try:
            require()                   # refused before anything starts: the user asked for it
        except VizUnavailable as exc:
            print('uhlm-graph: %s' % exc, file=sys.stderr)
            return 2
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
    from sim_node.world import load_world, WorldError
    try:
        spec = load_world(args.world)
        robots = robot_layouts(spec, args, layout)
    except (WorldError, ValueError) as exc:
        print('uhlm-graph: %s' % exc, file=sys.stderr)
        return 2
    os.makedirs(out_dir, exist_ok=True)
    # Several robots: each its own folder in the run (its tables, plots and model).
    model_file = os.path.join(out_dir, '{robot}' if robots else '', 'model.npz')
    models = {lay.robot: model_file.format(robot=lay.robot) for lay in robots} or \
        {'': model_file}
    for path in models.values():
        os.makedirs(os.path.dirname(path), exist_ok=True)
        if args.load_model:         # every robot starts from the same learned state
            shutil.copyfile(args.load_model, path)
    try:
        params = build_params(args, model_file, layout, robots)
    except ValueError as exc:
        print('uhlm-graph: %s' % exc, file=sys.stderr)
        return 2
    params_file = os.path.join(out_dir, 'params.yaml')
    with open(params_file, 'w') as f:
        yaml.safe_dump(params, f, sort_keys=True)

    domain_id = choose_domain_id(args.domain_id)
    env = node_environment(domain_id)
    for name in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTDDS_BUILTIN_TRANSPORTS',
                 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        if name in env:
            os.environ[name] = env[name]    # the monitor node in this process too
        else:
            os.environ.pop(name, None)
    # The bag's schemas come from the installed .msg files, found as the nodes find theirs.
    os.environ['AMENT_PREFIX_PATH'] = env['AMENT_PREFIX_PATH']
    shm_before = shm_entries()
    procs = NodeProcesses(out_dir, params_file, env, robots or layout, executor=args.executor)
    print('uhlm-graph: %s, %d episodes, learner %s, %s, ROS_DOMAIN_ID=%d%s%s\n  run folder: %s'
          % (spec.name, args.episodes, args.learner, args.mode, domain_id,
             ', namespace ' + layout.namespace if layout.namespace else '',
             ', robots ' + ', '.join(lay.robot for lay in robots) if robots else '', out_dir),
          flush=True)
    wall0 = time.monotonic()
    monitor = bag = None
    code, failure = 0, ''
    saved = None
    try:
        # The monitor first: it looks for a graph already on this domain and namespace, before
        # our nodes exist to be confused with it (afterwards _drive's check watches for twins).
        monitor = GraphMonitor(domain_id=domain_id, layouts=robots or [layout],
                               executor=args.executor)
        stop.monitor = monitor
        if stop.requested:
            monitor.cancel()
        busy = monitor.nodes_present(STRANGER_DISCOVERY)
        if busy:
            code, failure = 1, busy_message(domain_id, busy)
        elif not stop.requested:
            if getattr(args, 'bag', True):
                try:
                    monitor.start_bag(os.path.join(out_dir, BAG_FILE))
                except (LookupError, OSError, ValueError) as exc:   # a missing .msg, a disk
                    code, failure = 1, 'cannot record %s: %s (--no-bag runs without it)' % (
                        BAG_FILE, exc)
            if not failure and getattr(args, 'foxglove', None) is not None:
                failure = _start_live(monitor, args.foxglove)
                code = 1 if failure else code
            if not failure:
                procs.start()
                code, failure = _drive(args, monitor, procs, stop)
    finally:
        # What our processes hold in /dev/shm: after a clean stop none of it may remain
        # (other users' files on a shared machine do not count).
        ours = shm_open_by(procs.pids() + [os.getpid()])
        cpu = procs.cpu_seconds()           # the run's, before the stop's own work
        if monitor is not None and procs.procs and procs.dead() is None:
            monitor.cancelled = False       # the clean-up calls below must be able to wait
            monitor.set_paused(True)
            saved = monitor.save_model()
        codes = procs.stop()
        names = [lay.robot for lay in robots] or ['']
        if monitor is not None:
            # Refused for a busy domain: what the monitor heard is the other graph's.
            recs = monitor.records() if procs.procs else [(n, RunRecorder()) for n in names]
            monitor.close()
            bag = monitor.bag_info()
        else:
            recs = [(n, RunRecorder()) for n in names]
    critic_values = params[(robots[0] if robots else layout).params_key(
        'critic_node')]['ros__parameters']
    for _, rec in recs:
        rec.award_parameters = {p.name: critic_values[p.name] for p in CRITIC_PARAMS}
    rec = recs[0][1]
    if stop.requested and not failure:
        failure = ''
        print('\nuhlm-graph: interrupted: %d/%d episodes recorded, model saved: %s'
              % (len(rec.episodes), args.episodes, bool(saved and saved[0])), flush=True)
    if failure:
        print('\nuhlm-graph: %s' % failure, file=sys.stderr)
    leftover = sorted((shm_entries() & ours) - shm_before)
    orphans = [n for n, c in codes.items() if c is None]
    if args.save_model:
        for name, path in models.items():
            if os.path.exists(path):
                # Several robots: <stem>.<robot>.npz each.
                target = args.save_model if not name else '%s.%s.npz' % (
                    os.path.splitext(args.save_model)[0], name)
                shutil.copyfile(path, target + '.tmp')
                os.replace(target + '.tmp', target)
    summary = rec.summary(
        world=spec.name, learner=args.learner, seed=args.seed, mode=args.mode,
        requested_episodes=args.episodes, ros_domain_id=domain_id,
        namespace=layout.namespace or '/', remaps=list(args.remap),
        wall_time=time.monotonic() - wall0, exit_codes=codes, orphans=orphans,
        dev_shm_left=leftover,
        model_file=models[''] if '' in models and os.path.exists(models['']) else None,
        model_saved=bool(saved and saved[0]), interrupted=stop.requested,
        warnings=procs.warnings(),
        respawns={n: k for n, k in procs.restarts.items() if k},
        cpu_seconds=cpu, bag=bag,
        failure=failure or None, command=' '.join(sys.argv))
    if robots:
        summary = write_robots(recs, spec, summary, out_dir, models)
        for name, robot_rec in recs:
            print('\n%s:' % name, end='')
            print_summary(robot_rec, summary['robots'][name], os.path.join(out_dir, name))
        print('\nall robots: %d/%d robot-episodes reached the goal\nrun folder: %s'
              % (summary['successes'], summary['episodes'], out_dir))
        for name in ('trajectories.png', 'summary.json', 'params.yaml', BAG_FILE):
            if os.path.exists(os.path.join(out_dir, name)):
                print('  %s' % os.path.join(out_dir, name))
    else:
        rec.write(out_dir, spec=spec, summary=summary, plots=bool(rec.episodes))
        print_summary(rec, summary, out_dir)
    if orphans:
        print('uhlm-graph: processes did not stop: %s' % ', '.join(orphans), file=sys.stderr)
        code = code or 1
    unclean = ['%s (code %s)' % (n, c) for n, c in codes.items() if c not in (0, None)]
    if unclean and not failure:
        print('uhlm-graph: stopped with a non-zero exit: %s; see %s' % (
            ', '.join(unclean), os.path.join(out_dir, 'logs')), file=sys.stderr)
    return code


def _start_live(monitor, port):
    """Start the --foxglove live view; '' or why the run stops."""
    from uhlm_ros.graph.foxglove import layout_path, VizError
    try:
        view = monitor.start_live(port)
    except (VizError, LookupError, ValueError) as exc:
        return str(exc)
    layout = layout_path()
    print('  live view: %s (Foxglove: Open connection, Foxglove WebSocket)%s'
          % (view.url, '; layout %s' % layout if layout else ''), flush=True)
    return ''


# How long after a restart the twin check leaves that node's name alone: a killed process's
# DDS participant stays in the graph until its lease runs out (Fast DDS: 20 s by default).
RESPAWN_TWIN_GRACE = 30.0
# Once a restarted node's endpoints are all discovered, how long more before the sim goes on.
RESPAWN_SETTLE = 1.0


def _drive(args, monitor, procs, stop):
    """Wait for the loop to connect, un-pause the sim and follow the episodes (restarting a
    node that dies on the way, --respawn)."""
    def died():
        dead = procs.dead()
        if dead is not None:
            return '%s exited with code %s; its last lines:\n%s' % (
                dead[0], dead[1], procs.tail(dead[0]))
        twins = monitor.duplicate_nodes(ignore=procs.restarted_within(RESPAWN_TWIN_GRACE))
        return busy_message(monitor.domain_id, twins) if twins else ''

    limit = getattr(args, 'respawn', 0)
    deadline = time.monotonic() + args.startup_timeout
    pending = procs.not_running
    while True:
        missing = monitor.wait_until_ready(max(0.0, deadline - time.monotonic()), check=died,
                                           pending=pending)
        if stop.requested:
            return 0, ''
        # (also a death just after the loop was seen whole)
        missing = missing or [reason for reason in [died()] if reason]
        dead = procs.dead()
        # A node killed by a signal while the graph starts (SIGKILL, the OOM killer) is
        # restarted as one dying mid-run is (the sim is still paused: no episode to end); one
        # that exits by itself (a bad parameter) ends the run at once, with its log.
        if missing and dead is not None and dead[1] is not None and dead[1] < 0 and \
                not respawn_decision(dead[0], dead[1], procs.restarts[dead[0]], limit):
            pending = _restart(monitor, procs, dead[0], limit)
            continue
        break
    if missing:
        reason = missing[0]
        if reason.startswith('another graph runs'):
            return 1, reason
        if ' exited with code ' in reason:
            return 1, reason.replace('; its last lines', ' during start-up; its last lines')
        return 1, 'the graph did not connect within %.0f s: %s' % (
            args.startup_timeout, '; '.join(missing))
    monitor.forget()        # our sim is still paused: nothing heard so far is ours
    if monitor.set_paused(False) is None:
        return 1, 'the sim did not answer %s' % monitor.layout.resolve(
            'sim_node', '~/set_paused')
    with progress(args.episodes, desc='episodes', unit='ep', stream=sys.stdout) as bar:
        reported = set()

        def on_end(e):
            if e.key in reported:       # wait_for_episodes reports them all again each call
                return
            reported.add(e.key)
            bar.update(1)
            bar.set_postfix_str('episode %d: %s in %d steps' % (e.episode, e.event, e.steps))
        deadline = time.monotonic() + args.timeout
        while True:
            ends = monitor.wait_for_episodes(args.episodes, deadline - time.monotonic(),
                                             on_end=on_end, check=died)
            if stop.requested or len(ends) >= args.episodes:
                break
            dead = procs.dead()
            if dead is None:
                break
            name, code = dead
            reason = respawn_decision(name, code, procs.restarts[name], limit)
            if reason:
                return 1, '%s; its last lines:\n%s' % (reason, procs.tail(name))
            failure = _respawn(args, monitor, procs, name, limit, died, deadline)
            if failure:
                return 1, failure
    if stop.requested:
        monitor.cancelled = False
        monitor.settle()
        return 0, ''
    if len(ends) >= args.episodes:
        monitor.settle()
        return 0, ''
    reason = died()
    if reason:
        return 1, reason
    if time.monotonic() >= deadline:
        return 1, 'timed out after %.0f s with %d/%d episodes' % (
            args.timeout, len(ends), args.episodes)
    return 1, 'stopped with %d/%d episodes' % (len(ends), args.episodes)


def _restart(monitor, procs, name, limit):
    """Start node ``name`` again (--respawn); return what wait_until_ready must also wait for:
    the new process to run and every one of its own endpoints to be discovered (the dead
    process's stay in the graph until their DDS lease runs out)."""
    print('\nuhlm-graph: %s exited with code %s: restarting it (%d of %d)'
          % (name, procs.procs[name].returncode, procs.restarts[name] + 1, limit), flush=True)
    old = monitor.endpoints_of(name)
    need = sum(1 for node, _, _ in LOOP if node == name.rsplit('/', 1)[-1])
    procs.restart(name, limit)

    def pending():
        new = len(monitor.endpoints_of(name) - old)
        return procs.not_running() + ([] if new >= need else [
            '%s: %d/%d endpoints of the restarted process discovered' % (name, new, need)])
    return pending


def _respawn(args, monitor, procs, name, limit, died, deadline):
    """Restart node ``name`` while the sim is paused; once the loop is whole again, end the
    episode under way (aborted) and go on from a fresh one. '' on success (or when another
    node died meanwhile: the caller decides about it), else why the run stops."""
    if monitor.set_paused(True) is None:
        return '%s died and the sim did not answer %s' % (
            name, monitor.layout.resolve('sim_node', '~/set_paused'))
    pending = _restart(monitor, procs, name, limit)
    missing = monitor.wait_until_ready(min(args.startup_timeout, deadline - time.monotonic()),
                                       check=died, pending=pending)
    if not missing:
        # The other nodes discover the new process about when the monitor does; room for their
        # endpoints to match it (a first command lost costs lockstep_timeout).
        monitor.spin_for(RESPAWN_SETTLE)
    if monitor.cancelled:
        return ''
    if missing:
        if procs.dead() is not None:
            return ''
        return '%s did not come back within %.0f s of its restart: %s' % (
            name, args.startup_timeout, '; '.join(missing))
    if monitor.next_episode() is None:
        return 'the sim did not answer %s' % monitor.layout.resolve('sim_node',
                                                                    '~/next_episode')
    if monitor.set_paused(False) is None:
        return 'the sim did not answer %s' % monitor.layout.resolve('sim_node', '~/set_paused')
    return ''


def write_robots(recs, spec, summary, out_dir, models):
    """A run of several robots: each robot's tables, plots and summary in its own folder, and
    the run's summary.json with every robot's (``robots``) and the run's totals, and one
    trajectories.png with every robot. Returns the run's summary."""
    per_robot = {}
    index = {r.name: i for i, r in enumerate(spec.robots)}
    for name, rec in recs:
        robot_summary = dict(rec.summary(world=spec.name, robot=name,
                                         wall_time=summary['wall_time']),
                             model_file=models[name] if os.path.exists(models[name]) else None)
        rec.write(os.path.join(out_dir, name), spec=spec.for_robot(index[name]),
                  summary=robot_summary, plots=bool(rec.episodes))
        per_robot[name] = robot_summary
    if any(rec.episodes for _, rec in recs):
        plot_fleet(recs, spec.first_robots(len(recs)), os.path.join(out_dir, 'trajectories.png'))
    total = dict(summary)
    # The run's totals are over robot-episodes (one per robot per shared episode).
    for key in ('episodes', 'successes', 'clusters_created', 'collisions'):
        if key in total:
            total[key] = sum(s.get(key, 0) for s in per_robot.values())
    total['success_rate'] = (total['successes'] / total['episodes']) if total.get('episodes') \
        else float('nan')
    total['outcomes'] = {name: s['outcomes'] for name, s in per_robot.items()}
    total['robots'] = per_robot
    with open(os.path.join(out_dir, 'summary.json'), 'w') as f:
        json.dump(jsonable(total), f, indent=2, sort_keys=True)
    return total


def print_summary(rec, summary, out_dir):
    print('\n%-8s %-9s %6s %9s %7s %10s %9s' % ('episode', 'outcome', 'steps', 'path (m)',
                                                'ratio', 'collisions', 'clusters'))
    for e in rec.episodes:
        print('%-8i %-9s %6d %9.2f %7.2f %10d %9i' % (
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
                 'summary.json', 'model.npz', BAG_FILE):
        path = os.path.join(out_dir, name)
        if os.path.exists(path):
            print('  %s' % path)


def main(argv=None):
    """Console script `uhlm-graph`."""
    args = parse_args(argv)
    # Ctrl-C reaches this process only (children run in their own sessions); we stop them.
    stop = _Stop()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    sys.exit(run(args, stop))
