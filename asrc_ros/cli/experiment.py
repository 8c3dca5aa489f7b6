"""
``asrc_experiment``: one closed-loop run through the ROS 2 nodes, as separate OS processes.

Starts ``asrc_simulator`` and ``asrc_controller`` with the same merged parameter file, records
their topics from this process, stops them cleanly (SIGINT to each child, then wait), and
reports the paper's metrics as ``asrc_run`` does. Lockstep by default (deterministic, as fast
as the processes allow); ``--wall`` runs the simulator free at its rate on the wall clock.

Examples
--------
::

    asrc_experiment --params-file asrc1 --json
    asrc_experiment --params-file asmc --wall --duration 10
    asrc_experiment --paper
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

import yaml

from ..core.errors import AsrcError
from ..core.experiment import ExperimentResult, result_from_samples
from ..core.odometry import yaw_from_quaternion
from ..core.plant import PlantParams
from .common import add_run_arguments
from .run import drive

__all__ = ['main', 'run_ros']


def _write_params(params: dict, path: Path) -> None:
    doc = {node: {'ros__parameters': values} for node, values in params.items()}
    path.write_text(yaml.safe_dump(doc, sort_keys=True))


def _spawn(module: str, params_file: Path, extra: Sequence[str], env: dict,
           log) -> subprocess.Popen:
    cmd = [sys.executable, '-m', module, '--ros-args', '--params-file', str(params_file)]
    for item in extra:
        cmd += ['-p', item]
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(procs: Sequence[subprocess.Popen], timeout: float = 10.0) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for proc in procs:
        try:
            proc.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _check_alive(procs: Sequence[subprocess.Popen], log) -> None:
    """Raise, with the end of the nodes' log, if a child has exited."""
    for proc in procs:
        if proc.poll() is not None:
            log.seek(0)
            tail = log.read().strip().splitlines()[-3:]
            raise AsrcError(f'{proc.args[2]} exited with {proc.returncode}: ' + ' | '.join(tail))


def run_ros(params: dict, duration: float, *, lockstep: bool = True,
            progress=None, stall_timeout: float = 20.0) -> ExperimentResult:
    """
    Run one experiment through the nodes and return its signals and metrics.

    Parameters
    ----------
    params : dict
        node -> flat parameters, as :func:`asrc_ros.core.config.load_params` returns.
    duration : float
        Simulated seconds.
    lockstep : bool
        Lockstep (default) or free-running on the wall clock.
    progress : callable, optional
        Called with the fraction done, now and then.
    stall_timeout : float
        Wall seconds without a new sample before the run is abandoned.

    """
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from ..nodes.common import HISTORY_QOS, stamp_to_sec

    rate = params['asrc_controller']['rate_hz']
    period = 1.0 / rate
    n = max(1, int(round(duration / period)))
    sim = dict(params['asrc_simulator'], rate_hz=rate, lockstep=lockstep, duration=n * period,
               wait_for_subscribers=2)
    PlantParams.from_values(sim)                        # fail here, not in a child
    from ..core.experiment import Controller
    Controller(params['asrc_controller'])

    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='asrc_experiment_') as tmp:
        pfile = Path(tmp) / 'params.yaml'
        _write_params({'asrc_controller': params['asrc_controller'], 'asrc_simulator': sim},
                      pfile)
        rclpy.init()
        node = rclpy.create_node('asrc_experiment')
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        states: dict[float, list[float]] = {}
        truth: dict[float, tuple] = {}
        subs = [node.create_subscription(
            JointState, 'asrc_controller/state',
            lambda m: states.__setitem__(stamp_to_sec(m.header.stamp), list(m.position)),
            HISTORY_QOS)]

        def on_truth(m):
            p = m.pose.pose
            truth[stamp_to_sec(m.header.stamp)] = (
                p.position.x, p.position.y, yaw_from_quaternion(p.orientation.z, p.orientation.w))
        subs.append(node.create_subscription(Odometry, 'ground_truth', on_truth, HISTORY_QOS))
        log = open(Path(tmp) / 'nodes.log', 'w+')
        procs = [_spawn('asrc_ros.nodes.simulator', pfile, [], env, log),
                 _spawn('asrc_ros.nodes.controller', pfile, [], env, log)]
        try:
            # The simulator starts once this node subscribes joint_states too; do that only
            # when both recorded publishers are matched, so no sample is lost.
            deadline = time.monotonic() + stall_timeout
            while any(sub.get_publisher_count() < 1 for sub in subs):
                rclpy.spin_once(node, timeout_sec=0.05)
                if time.monotonic() > deadline:
                    raise AsrcError(f'the nodes did not appear within {stall_timeout:g} s')
                _check_alive(procs, log)
            node.create_subscription(JointState, 'joint_states', lambda m: None, qos)
            last_count, last_change = 0, time.monotonic()
            while len(states) < n:
                rclpy.spin_once(node, timeout_sec=0.05)
                if len(states) != last_count:
                    last_count, last_change = len(states), time.monotonic()
                    if progress is not None and last_count % max(1, n // 20) == 0:
                        progress(last_count / n)
                _check_alive(procs, log)
                if time.monotonic() - last_change > stall_timeout:
                    raise AsrcError(f'no sample for {stall_timeout:g} s after {last_count} of '
                                    f'{n}; are the nodes discovering each other?')
            for _ in range(20):                        # the last ground truth may trail
                if len(truth) >= n:
                    break
                rclpy.spin_once(node, timeout_sec=0.05)
        finally:
            _stop(procs)
            node.destroy_node()
            rclpy.try_shutdown()
            log.close()

    result = result_from_samples(states, truth, PlantParams.from_values(sim), n)
    result.metrics['controller'] = params['asrc_controller']['controller']  # type: ignore
    return result


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog='asrc_experiment',
        description='Run the controller and the simulated Pioneer 3 as ROS 2 nodes (separate '
                    'processes, real DDS), record the run and print the paper\'s metrics.')
    add_run_arguments(ap)
    ap.add_argument('--wall', action='store_true',
                    help='free-running on the wall clock instead of lockstep')
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``asrc_experiment``."""
    args = _parser().parse_args(argv)
    return drive('asrc_experiment', args,
                 lambda params, duration, progress: run_ros(
                     params, duration, lockstep=not args.wall, progress=progress))


if __name__ == '__main__':
    sys.exit(main())
