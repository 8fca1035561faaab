"""What the live view costs: the same uhlm-graph run without ``--foxglove``, with it and no
client, and with it and a client subscribed to every channel (a WebSocket client speaking the
Foxglove protocol, reading as fast as it can, as the app would), back to back in rounds, on
the same world, seed and domain.

Per run: lockstep steps/s (steps.csv rows over the episodes' wall time, start-up excluded, as
bench_bag.py counts them) and, with a client, the messages it received per channel. Prints each
run and the ratios of the mean rates. Needs the [viz] extra and websocket-client.

    .venv/bin/python benchmarks/bench_live.py [--world one_obstacle] [--episodes 10] [--rounds 1]
"""
import json
import os
import re
import struct
import subprocess
import tempfile
import threading

from bench_bag import comparison_parser, graph_command, lockstep_steps  # the sibling script


def _client(port, counts, done):
    import websocket
    ws = websocket.create_connection('ws://127.0.0.1:%d' % port, timeout=30,
                                     subprotocols=['foxglove.sdk.v1'])
    topics = {}
    try:
        while not done.is_set():
            msg = ws.recv()
            if isinstance(msg, str):
                info = json.loads(msg)
                if info['op'] == 'advertise':
                    subs = []
                    for c in info['channels']:
                        topics[len(topics) + 1] = c['topic']
                        subs.append({'id': len(topics), 'channelId': c['id']})
                    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
            elif msg and msg[0] == 1:
                topic = topics.get(struct.unpack_from('<I', msg, 1)[0], '?')
                counts[topic] = counts.get(topic, 0) + 1
    except Exception:
        pass                                    # the server closed the connection: run over
    finally:
        ws.close()


def one_run(args, mode):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        cmd = graph_command(args, out)
        if mode != 'plain':
            cmd += ['--foxglove', '0']
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        counts, done, thread = {}, threading.Event(), None
        for line in proc.stdout:
            found = re.search(r'live view: ws://localhost:(\d+)', line)
            if found and mode == 'client':
                thread = threading.Thread(target=_client, args=(int(found.group(1)), counts,
                                                                done), daemon=True)
                thread.start()
        proc.wait()
        done.set()
        if thread is not None:
            thread.join(timeout=10)
        if proc.returncode != 0:
            raise SystemExit('uhlm-graph exited with %d' % proc.returncode)
        steps, wall = lockstep_steps(out)
    return {'mode': mode, 'steps': steps, 'wall': wall, 'rate': steps / wall, 'counts': counts}


def main(argv=None):
    args = comparison_parser(__doc__.split('\n\n')[0], '--rounds').parse_args(argv)
    modes = ('plain', 'view', 'client')
    runs = []
    for i in range(args.rounds):
        for mode in modes[i % 3:] + modes[:i % 3]:        # the order rotates from round to round
            r = one_run(args, mode)
            runs.append(r)
            print('%-7s %5d steps in %6.2f s  %6.1f steps/s  %s' % (
                mode, r['steps'], r['wall'], r['rate'],
                ('client got %d messages (scan %d, tf %d, path %d)' % (
                    sum(r['counts'].values()), r['counts'].get('/scan', 0),
                    r['counts'].get('/tf', 0), r['counts'].get('/uhlm/path', 0)))
                if mode == 'client' else ''), flush=True)
    mean = {m: sum(r['rate'] for r in runs if r['mode'] == m) / args.rounds for m in modes}
    print('steps/s, --foxglove without a client / without --foxglove: %.3f; with a client: '
          '%.3f (%.1f, %.1f, %.1f; %d round(s))' % (
              mean['view'] / mean['plain'], mean['client'] / mean['plain'], mean['plain'],
              mean['view'], mean['client'], args.rounds))


if __name__ == '__main__':
    main()
