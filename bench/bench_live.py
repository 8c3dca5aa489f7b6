"""
Benchmark of the live view on a running loop; prints figures, asserts nothing.

``ros2 launch asrc_ros asrc_sim.launch.py config:=CONFIG live:=true`` in a private domain,
then for ``--seconds`` each: the CPU share of every node's process and the simulator's periods
without their answer (its /diagnostics), with no Foxglove client, and with one client
(test/js/live_client.mjs, under SCHED_IDLE unless ``--client-cpu``: as an app on another machine)
subscribed to every channel, whose message rates are printed too;
``--layout``: the client reads only the layout's topics; ``--no-live``: the same loop without
asrc_live, for comparison.

Run: ``.venv/bin/python bench/bench_live.py [--config asrc1|arm2] [--seconds 10]``.
Needs the ros2 CLI in the environment and ``npm ci --prefix test/js``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
JS = ROOT / 'test' / 'js'


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def nodes(launch: psutil.Process) -> dict[str, psutil.Process]:
    """Return the launch's node processes by name (asrc_simulator ...)."""
    out = {}
    for proc in launch.children(recursive=True):
        try:
            line = ' '.join(proc.cmdline())
        except psutil.Error:
            continue
        for name in ('asrc_simulator', 'asrc_controller', 'asrc_live'):
            if f'asrc_ros.entry {name}' in line:
                out[name] = proc
    return out


def cpu(procs: dict[str, psutil.Process], seconds: float) -> dict[str, float]:
    for proc in procs.values():
        proc.cpu_percent()
    time.sleep(seconds)
    return {name: round(proc.cpu_percent(), 1) for name, proc in procs.items()}


def late_share(domain_env: dict, seconds: float) -> str:
    """Return the simulator's periods without their answer over ``seconds`` (/diagnostics)."""
    code = f"""
import rclpy, time
from diagnostic_msgs.msg import DiagnosticArray
rclpy.init()
node = rclpy.create_node('bench_live_diag')
seen = []
def on(msg):
    for s in msg.status:
        if 'loop' in s.name:
            seen.append({{kv.key: int(kv.value) for kv in s.values}})
node.create_subscription(DiagnosticArray, '/diagnostics', on, 10)
end = time.monotonic() + {seconds}
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
if len(seen) >= 2:
    a, b = seen[0], seen[-1]
    late = b['late_periods'] - a['late_periods']
    total = late + b['answered_periods'] - a['answered_periods']
    print(f'{{late}} of {{total}} periods late ({{100 * late / max(total, 1):.2f}} %)')
else:
    print('no /diagnostics')
"""
    return subprocess.run([sys.executable, '-c', code], env=domain_env, capture_output=True,
                          text=True, timeout=seconds + 60).stdout.strip()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--config', default='asrc1')
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--layout', action='store_true',
                    help="the client reads config/asrc_live.json's topics, not every one")
    ap.add_argument('--client-cpu', action='store_true',
                    help='run the client at normal priority (as an app on this machine)')
    ap.add_argument('--no-live', action='store_true',
                    help='the loop alone (live:=false), for comparison')
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / 'test'))
    from ros2cli import Ros2, find_ros2
    from rosutil import RosSession
    exe, how = find_ros2()
    node = shutil.which('node')
    if exe is None or node is None:
        print(f'bench_live: needs ros2 ({how}) and node', file=sys.stderr)
        return 2
    domain = RosSession.next_domain()
    ros2 = Ros2(exe, domain, daemon=False)
    port = free_port()
    tmp = Path(tempfile.mkdtemp(prefix='bench_live_'))
    launch = ros2.start('launch', 'asrc_ros', 'asrc_sim.launch.py', f'config:={args.config}',
                        f'live:={str(not args.no_live).lower()}', f'live_port:={port}',
                        log=tmp / 'launch.log')
    try:
        deadline = time.monotonic() + 60
        procs: dict = {}
        while len(procs) < 3 - args.no_live and time.monotonic() < deadline:
            time.sleep(0.5)
            procs = nodes(psutil.Process(launch.pid))
        time.sleep(3.0)                                  # past the start-up
        env = dict(ros2.env)
        with ThreadPoolExecutor(1) as pool:
            late = pool.submit(late_share, env, args.seconds)
            usage = cpu(procs, args.seconds)
        print(f"{args.config}, {'without asrc_live' if args.no_live else 'no client'}: CPU % "
              f'{usage}; {late.result()}')
        if args.no_live:
            return 0
        plan = {'url': f'ws://127.0.0.1:{port}', 'wait': ['/live/tracking'],
                'count': [], 'warmup': 1.0, 'seconds': args.seconds}
        probe = json.loads(subprocess.run([node, str(JS / 'live_client.mjs'), json.dumps(
            {'url': plan['url'], 'wait': ['/live/tracking']})], cwd=JS, capture_output=True,
            text=True, timeout=60).stdout)
        plan['count'] = sorted(ch['topic'] for ch in probe['channels'])
        if args.layout:                       # the layout's topics (what its panels read)
            plan['count'] = ['/joint_states', '/live/law', '/live/parameter_changes',
                             '/live/scene', '/live/tracking', '/live/transforms',
                             '/robot_description']
        # the client as a Foxglove app on another machine would be: not competing for the CPU
        idle = ['chrt', '--idle', '0'] if shutil.which('chrt') and not args.client_cpu else []
        client = subprocess.Popen([*idle, node, str(JS / 'live_client.mjs'), json.dumps(plan)],
                                  cwd=JS, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                  text=True)
        time.sleep(1.5)
        with ThreadPoolExecutor(1) as pool:
            late = pool.submit(late_share, env, args.seconds)
            usage = cpu(procs, args.seconds)
            late = late.result()
        got = json.loads(client.communicate(timeout=120)[0])
        print(f'{args.config}, a client on {len(plan["count"])} channels: CPU % {usage}; '
              f'{late}')
        print('  rates [1/s]:', {t: round(r, 1) for t, r in sorted(got['rates'].items())})
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            launch.wait(30)
        ros2.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
