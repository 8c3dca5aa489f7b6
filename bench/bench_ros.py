"""
Benchmark of the ROS 2 loop over real DDS; prints figures, asserts nothing.

- ``latency``: JointState published -> the torque computed from it received, p50 / p99, for
  ``asrc_controller`` with the SingleThreadedExecutor and with the EventsExecutor, beside a bare
  rclpy echo between two processes with the same messages (``echo_node.py``), in one run;
- ``jitter``: period jitter of the free-running simulator's 50 Hz JointStates, p99 / max,
  over ``--jitter-seconds`` (default 600, the issue's 10 minutes);
- ``maxrate``: the highest control rate at which fewer than 0.1 % of periods miss their
  command (the command answering a JointState arrives before the next one is due);
- ``lockstep``: wall time and real-time factor of the 60 s paper run through both nodes;
- ``kilohertz``: both nodes free-running at ``--khz-rate`` (default 1000 Hz) for
  ``--khz-seconds`` (default 600): the share of the simulator's periods stepped without the
  answer to its last JointState, from its /diagnostics (target < 0.1 %); ``--khz-composed``
  runs both nodes in one process (``asrc_composed``). Before and after, for
  ``--khz-floor-seconds`` each, the host's own floor: a bare ``time.sleep`` loop at the same
  rate, in a process of the same scheduling, re-phased the same way, and the share of its
  ticks more than half a period late (what the VM's timer gives any process);
  ``--khz-record`` runs ``asrc_recorder`` beside the loop (a reader outside it: the loop then
  publishes on DDS as well), at normal priority;
- ``floor``: that loop alone;
- ``preview``: ``latency``'s figures for ``asrc_controller`` without and with ``~/preview``
  requests at 10 Hz (``--preview-rate``) beside the loop, side by side, with the answers'
  share of the samples.

Run: ``.venv/bin/python bench/bench_ros.py [latency jitter maxrate lockstep]``.
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a private ROS_DOMAIN_ID are set here.
"""

from __future__ import annotations

import argparse
import os
import signal
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '77')

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from asrc_ros.core.plants.pioneer3 import PlantParams  # noqa: E402

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def spawn(args, prefix=()):
    return subprocess.Popen([*prefix, sys.executable, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)


def stop(proc):
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


class Driver:
    """Stands in for the simulator: publishes JointStates at a rate, times the answers."""

    def __init__(self):
        self.node = rclpy.create_node('asrc_bench_driver')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.pub = self.node.create_publisher(JointState, 'joint_states', QOS)
        self.sent: dict[str, int] = {}
        self.latency_ns: list[int] = []
        self.answered: set[str] = set()
        self.sub = self.node.create_subscription(Float64MultiArray, 'wheel_torques',
                                                 self._on_answer, QOS)
        self.msg = JointState(name=list(PlantParams.joints),
                              position=[0.0, 0.0], velocity=[0.0, 0.0])
        self.k = 0                           # stamps keep increasing across runs

    def _on_answer(self, msg):
        now = time.perf_counter_ns()
        label = msg.layout.dim[0].label if msg.layout.dim else ''
        sent = self.sent.get(label)
        if sent is not None and label not in self.answered:
            self.answered.add(label)
            self.latency_ns.append(now - sent)

    def wait_matched(self, timeout=20.0):
        deadline = time.monotonic() + timeout
        while self.pub.get_subscription_count() < 1 or self.sub.get_publisher_count() < 1:
            self.executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise SystemExit('bench: the node under test did not appear')
        for _ in range(20):
            self.executor.spin_once(timeout_sec=0.01)

    def run(self, rate: float, n: int, every_period=None):
        """Publish ``n`` JointStates at ``rate``; return latencies and the missed fraction.

        ``every_period`` is called once a period, before its JointState.
        """
        self.sent.clear()
        self.answered.clear()
        self.latency_ns.clear()
        period = 1.0 / rate
        t_next = time.perf_counter()
        missed = 0
        prev_label = None
        for _ in range(n):
            self.k += 1
            while True:                      # spin until the next period is due
                left = t_next - time.perf_counter()
                if left <= 0:
                    break
                self.executor.spin_once(timeout_sec=min(left, 0.002))
            if prev_label is not None and prev_label not in self.answered:
                missed += 1
            if every_period is not None:
                every_period()
            t = self.k * 0.02                # stamps step as the 50 Hz simulator's would
            ns = int(round(t * 1e9))
            self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(ns, 10 ** 9)
            self.msg.position = [4.0 * t, 3.0 * t]
            self.msg.velocity = [4.0, 3.0]
            label = f'wheel {self.msg.header.stamp.sec}.{self.msg.header.stamp.nanosec:09d}'
            self.sent[label] = time.perf_counter_ns()
            self.pub.publish(self.msg)
            prev_label = label
            t_next += period
        end = time.perf_counter() + 0.2
        while time.perf_counter() < end:
            self.executor.spin_once(timeout_sec=0.01)
        return np.array(self.latency_ns) / 1e3, missed / max(1, n - 1)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def latency(args):
    driver = Driver()
    rows = []
    setups = [('rclpy echo (floor), single', ['bench/echo_node.py', '--executor', 'single']),
              ('rclpy echo (floor), events', ['bench/echo_node.py', '--executor', 'events']),
              ('asrc_controller, single', ['-m', 'asrc_ros.nodes.controller', '--executor',
                                           'single', '--ros-args', '-p', 'sensor_timeout:=5.0']),
              ('asrc_controller, events', ['-m', 'asrc_ros.nodes.controller', '--executor',
                                           'events', '--ros-args', '-p', 'sensor_timeout:=5.0'])]
    for name, cmd in setups:
        proc = spawn(cmd)
        try:
            driver.wait_matched()
            driver.run(50.0, 50)                        # warm up
            lat, _ = driver.run(50.0, args.samples)
        finally:
            stop(proc)
        rows.append((name, np.percentile(lat, 50), np.percentile(lat, 99), len(lat)))
        time.sleep(0.5)
    driver.close()
    print(f'closed-loop latency, JointState published -> its torque received, 50 Hz, '
          f'{args.samples} samples each')
    for name, p50, p99, count in rows:
        print(f'  {name:30s} p50 {p50:7.0f} us   p99 {p99:7.0f} us   ({count} answers)')
    floor = {r[0].split(', ')[1]: r[1] for r in rows[:2]}
    for name, p50, _, _ in rows[2:]:
        ex = name.split(', ')[1]
        print(f'  {name:30s} p50 / echo p50 ({ex}) = {p50 / floor[ex]:.2f}')


def preview(args):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    driver = Driver()
    client = driver.node.create_client(SetParameters, 'asrc_controller/preview')
    request = SetParameters.Request(parameters=[Parameter(
        name='asrc.varpi', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                double_value=0.1))])
    asked, answered = [], []
    every = max(1, round(50.0 / args.preview_rate))

    def ask():
        if driver.k % every == 0:
            asked.append(client.call_async(request))
        answered.extend(f for f in asked if f.done() and f not in answered)
    proc = spawn(['-m', 'asrc_ros.nodes.controller', '--ros-args', '-p', 'sensor_timeout:=5.0'])
    rows = []
    try:
        driver.wait_matched()
        driver.run(50.0, 50)                            # warm up
        client.wait_for_service(timeout_sec=10.0)
        driver.run(50.0, 50, ask)                       # the prediction process started
        for name, hook in (('without previews', None),
                           (f'previews at {50.0 / every:g} Hz', ask),
                           ('without previews, again', None)):
            asked.clear()
            answered.clear()
            lat, missed = driver.run(50.0, args.samples, hook)
            ok = sum(f.result().results[0].successful for f in answered)
            rows.append((name, np.percentile(lat, 50), np.percentile(lat, 99), lat.max(),
                         missed, ok, len(asked)))
    finally:
        stop(proc)
        driver.close()
    print(f'asrc_controller, JointState published -> its torque received, 50 Hz, '
          f'{args.samples} samples each')
    for name, p50, p99, top, missed, ok, n in rows:
        extra = f', {ok} of {n} previews answered' if n else ''
        print(f'  {name:28s} p50 {p50:6.0f} us  p99 {p99:6.0f} us  max {top:6.0f} us  '
              f'missed {100 * missed:.2f} %{extra}')


def jitter(args):
    proc = spawn(['-m', 'asrc_ros.nodes.simulator'])
    ctrl = spawn(['-m', 'asrc_ros.nodes.controller'])
    node = rclpy.create_node('asrc_bench_jitter')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    arrivals: list[int] = []
    stamps: list[float] = []

    def on_js(m):
        arrivals.append(time.perf_counter_ns())
        stamps.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
    node.create_subscription(JointState, 'joint_states', on_js, QOS)
    try:
        deadline = time.monotonic() + 20
        while len(arrivals) < 50 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        start = len(arrivals)
        end = time.monotonic() + args.jitter_seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        stop(ctrl)
        stop(proc)
        ex.shutdown()
        node.destroy_node()
    stamp_periods = np.diff(stamps[start:])
    arrival_periods = np.diff(arrivals[start:]) / 1e9
    for what, periods in (('simulator stamps (its timer)', stamp_periods),
                          ('arrival at a subscriber', arrival_periods)):
        dev = np.abs(periods - 0.02) * 1e3
        print(f'50 Hz period jitter, {what}, {args.jitter_seconds:g} s, {len(periods)} periods: '
              f'mean {periods.mean() * 1e3:.3f} ms, |dev| p99 {np.percentile(dev, 99):.3f} ms,'
              f' max {dev.max():.3f} ms')


def maxrate(args):
    driver = Driver()
    proc = spawn(['-m', 'asrc_ros.nodes.controller', '--executor', 'events', '--ros-args', '-p',
                  'sensor_timeout:=5.0'])
    best = None
    try:
        driver.wait_matched()
        for rate in (50, 100, 200, 300, 500, 700, 1000, 1500, 2000):
            n = int(rate * args.rate_seconds)
            _, missed = driver.run(float(rate), n)
            print(f'  {rate:5d} Hz: {100 * missed:6.2f} % of {n} periods missed their command')
            if missed < 0.001:
                best = rate
            else:
                break
    finally:
        stop(proc)
        driver.close()
    print(f'highest control rate with < 0.1 % missed periods: {best} Hz '
          '(controller with the EventsExecutor)')


def kilohertz(args):
    from diagnostic_msgs.msg import DiagnosticArray
    ros_args = ['--ros-args', '-p', f'rate_hz:={float(args.khz_rate)}', '-p',
                f'monitor_rate_hz:={float(args.khz_monitor)}']
    rt = ('chrt', '-f', str(args.khz_rt)) if args.khz_rt else ()
    before = host_floor(args, rt) if args.khz_floor_seconds > 0 else None
    if args.khz_composed:          # both nodes in one process (asrc_composed)
        import tempfile
        path = Path(tempfile.mkdtemp(prefix='asrc_bench_')) / 'khz_params.yaml'
        path.write_text(f'asrc_simulator:\n  ros__parameters:\n    path_length: '
                        f'{args.khz_path_length}\n')
        sim = spawn(['-m', 'asrc_ros.nodes.composed', '--executor', args.khz_executor,
                     '--intra-process', args.khz_intra, *ros_args, '--params-file', str(path)],
                    rt)
        ctrl = None
    else:
        sim = spawn(['-m', 'asrc_ros.nodes.simulator', '--executor', args.khz_executor,
                     *ros_args, '-p', f'path_length:={args.khz_path_length}'], rt)
        ctrl = spawn(['-m', 'asrc_ros.nodes.controller', '--executor', args.khz_executor,
                      *ros_args], rt)
    recorder, bag = None, None
    if args.khz_record:
        import tempfile
        bag = Path(tempfile.mkdtemp(prefix='asrc_bench_')) / 'bag'
        recorder = spawn(['-m', 'asrc_ros.nodes.recorder', '--executor', 'events',
                          '--ros-args', '-p', f'bag:={bag}'])
    node = rclpy.create_node('asrc_bench_khz')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    last: dict[str, int] = {}

    def on_diag(msg):
        for status in msg.status:
            if status.name == 'asrc_simulator: loop':
                last.update({kv.key: int(kv.value) for kv in status.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS)
    try:
        deadline = time.monotonic() + 30
        while last.get('answered_periods', 0) < 2 * args.khz_rate and \
                time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        first = dict(last)
        end = time.monotonic() + args.khz_seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
        final = dict(last)
    finally:
        if ctrl is not None:
            stop(ctrl)
        stop(sim)
        if recorder is not None:
            stop(recorder)
        ex.shutdown()
        node.destroy_node()
    if not first or not final:
        raise SystemExit('bench: no /diagnostics from the simulator')
    after = host_floor(args, rt) if args.khz_floor_seconds > 0 else None
    answered = final['answered_periods'] - first['answered_periods']
    late = final['late_periods'] - first['late_periods']
    periods = final['periods'] - first['periods']
    overrun = final['overrun_periods'] - first['overrun_periods']
    where = f'in one process (asrc_composed, intra-process {args.khz_intra})' \
        if args.khz_composed else 'as two processes'
    print(f'{args.khz_rate:g} Hz free-running, both nodes {where},'
          f' {args.khz_seconds:g} s ({args.khz_executor} executor'
          f'{"" if args.khz_composed else "s"}, monitor_rate_hz {args.khz_monitor:g}, path_length '
          f'{args.khz_path_length}'
          f'{f", SCHED_FIFO {args.khz_rt}" if args.khz_rt else ""}'
          f'{f", asrc_recorder to {bag}" if bag else ""}): {periods} periods stepped '
          f'({periods / args.khz_seconds:.1f} per s), {late} without the answer to the last '
          f'sample: {100 * late / max(1, answered + late):.3f} % (target < 0.1 %); '
          f'{overrun} ticks more than half a period late: {100 * overrun / max(1, periods):.3f} %')
    if bag is not None:
        import yaml
        meta = bag / 'metadata.yaml'
        counts = {t['topic_metadata']['name']: t['message_count'] for t in yaml.safe_load(
            meta.read_text())['rosbag2_bagfile_information']['topics_with_message_count']} \
            if meta.exists() else {}
        print(f'  the bag: {counts.get("/joint_states", 0)} joint_states, '
              f'{counts.get("/wheel_torques", 0)} wheel_torques (the whole run, start-up '
              f'included){"" if meta.exists() else "; no metadata.yaml: not finalized"}')
    if before is not None:
        print(f'  the host\'s floor, a bare time.sleep loop at {args.khz_rate:g} Hz in a process '
              f'of the same scheduling, {args.khz_floor_seconds:g} s before and after: '
              f'{before:.3f} % and {after:.3f} % of its ticks more than half a period late')
        floor_pct = 0.5 * (before + after)
        late_pct = 100 * overrun / max(1, periods)
        print('  late ticks against the host\'s floor: '
              + (f'{late_pct / floor_pct:.2f}x ({late_pct:.3f} % against {floor_pct:.3f} %)'
                 if floor_pct > 0 else f'{late_pct:.3f} % against a floor of 0 (no ratio)'))


def floor(args, quiet: bool = False) -> float:
    """Return the share of a bare sleep loop's ticks more than half a period late [%]."""
    period, n, late = 1.0 / args.khz_rate, 0, 0
    t0 = last = time.monotonic()
    due = t0 + period
    while True:
        wait = due - time.monotonic()
        if wait > 0.0:
            time.sleep(wait)
        now = time.monotonic()
        if now - t0 > args.khz_floor_seconds:
            break
        n += 1
        if now - last > 1.5 * period:       # as the simulator: count it, re-phase
            late += 1
            due = now + period
        else:
            due += period
        last = now
    share = 100.0 * late / max(1, n)
    if not quiet:
        print(f'floor: a bare time.sleep loop at {args.khz_rate:g} Hz, '
              f'{args.khz_floor_seconds:g} s: {n} ticks, {late} more than half a period late: '
              f'{share:.3f} %')
    return share


def host_floor(args, rt) -> float:
    """Return :func:`floor` of a new process of the scheduling ``rt`` (a ``chrt`` prefix)."""
    out = subprocess.run([*rt, sys.executable, __file__, 'floor', '--khz-rate',
                          str(args.khz_rate), '--khz-floor-seconds',
                          str(args.khz_floor_seconds)], capture_output=True, text=True,
                         check=True).stdout
    return float(out.rsplit(':', 1)[1].strip(' %\n'))


def lockstep(args):
    from asrc_ros.processes import run_ros
    from asrc_ros.core.config.files import load_params
    params = load_params([ROOT / 'config' / 'pioneer3.yaml', ROOT / 'config' / 'asrc1.yaml'])
    walls = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        run_ros(params, 60.0)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    print(f'lockstep 60 s paper run (ASRC1) through both nodes: {wall:.2f} s wall, '
          f'{60.0 / wall:.1f}x real time (best of {args.repeat}, start-up included)')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('parts', nargs='*', default=['latency', 'maxrate', 'lockstep', 'jitter',
                                                 'kilohertz'],
                    choices=['latency', 'jitter', 'maxrate', 'lockstep', 'kilohertz', 'floor',
                             'preview'])
    ap.add_argument('--khz-rate', type=float, default=1000.0)
    ap.add_argument('--khz-seconds', type=float, default=600.0)
    ap.add_argument('--khz-executor', default='events', choices=['events', 'single'])
    ap.add_argument('--khz-rt', type=int, default=0, metavar='PRIO',
                    help='run both nodes SCHED_FIFO at this priority (chrt -f; needs root)')
    ap.add_argument('--khz-path-length', type=int, default=600,
                    help="the simulator's path_length (600 poses take 2.6 ms to publish)")
    ap.add_argument('--khz-floor-seconds', type=float, default=60.0,
                    help="seconds of the host's floor before and after kilohertz (0: none)")
    ap.add_argument('--khz-record', action='store_true',
                    help='asrc_recorder beside the loop, recording its topics')
    ap.add_argument('--khz-composed', action='store_true',
                    help='both nodes in one process on one executor (asrc_composed)')
    ap.add_argument('--khz-intra', default='on', choices=['on', 'off'],
                    help="asrc_composed's --intra-process")
    ap.add_argument('--khz-monitor', type=float, default=50.0,
                    help='monitor_rate_hz of both nodes (0: every period)')
    ap.add_argument('--samples', type=int, default=1000, help='latency samples per setup')
    ap.add_argument('--preview-rate', type=float, default=10.0, help='previews per second')
    ap.add_argument('--jitter-seconds', type=float, default=600.0)
    ap.add_argument('--rate-seconds', type=float, default=5.0, help='seconds per rate tried')
    ap.add_argument('--repeat', type=int, default=3, help='lockstep runs (best of)')
    args = ap.parse_args()
    if args.khz_rt:
        lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
        if not lo <= args.khz_rt <= hi:
            ap.error(f'--khz-rt {args.khz_rt}: a SCHED_FIFO priority must be in [{lo}, {hi}]')
        if shutil.which('chrt') is None:
            ap.error(f'--khz-rt {args.khz_rt}: needs chrt (util-linux), not on PATH')
        probe = subprocess.run(['chrt', '-f', str(args.khz_rt), 'true'], capture_output=True,
                               text=True)
        if probe.returncode != 0:
            ap.error(f'--khz-rt {args.khz_rt}: SCHED_FIFO needs root or CAP_SYS_NICE '
                     f'({probe.stderr.strip().splitlines()[-1]})')
    os.chdir(ROOT)
    rclpy.init()
    try:
        for part in args.parts:
            if part == 'lockstep':
                rclpy.shutdown()                 # run_ros owns the default context
                lockstep(args)
                rclpy.init()
            else:
                globals()[part](args)
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
