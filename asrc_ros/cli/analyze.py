"""
``asrc_analyze BAG [BAG ...]``: the paper's metrics from recorded runs, without a ROS graph.

Reads ``/asrc_controller/state`` (every signal of every controller sample) and
``/ground_truth`` from each bag with rosbags' AnyReader and computes the metrics ``asrc_run``
reports, as a table or JSON. A bag that cannot be read is reported in one line and the others
are still analysed; the exit code is then 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from ..core.experiment import CONTROLLER_SIGNALS, ExperimentResult, result_from_samples
from ..core.odometry import yaw_from_quaternion
from ..core.plant import PlantParams
from .common import fail

__all__ = ['main', 'analyze_bag', 'BagError']

STATE_TOPIC = '/asrc_controller/state'
TRUTH_TOPIC = '/ground_truth'


class BagError(Exception):
    """A bag that cannot be analysed; the message says why."""


def analyze_bag(bag: Path, plant: PlantParams | None = None) -> ExperimentResult:
    """Signals and metrics of one recorded run."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import ReaderError as Rosbag2Error

    if not bag.exists():
        raise BagError(f'{bag}: no such bag')
    if bag.is_dir() and not (bag / 'metadata.yaml').is_file():
        hint = '; its recorder was killed? try asrc_recover' if any(bag.glob('*.mcap')) else ''
        raise BagError(f'{bag}: no metadata.yaml, not a finished bag{hint}')
    try:
        reader_cm = AnyReader([bag])
        reader = reader_cm.__enter__()
    except Exception as exc:  # rosbags raises several types for a non-bag
        raise BagError(f'{bag}: not a readable bag ({exc})') from None
    try:
        topics = {c.topic for c in reader.connections}
        if STATE_TOPIC not in topics:
            raise BagError(f'{bag}: no {STATE_TOPIC} (topics: {sorted(topics) or "none"})')
        states: dict[int, list[float]] = {}
        truth: dict[int, tuple[float, float, float]] = {}
        conns = [c for c in reader.connections if c.topic in (STATE_TOPIC, TRUTH_TOPIC)]
        try:
            for conn, _, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
                if conn.topic == STATE_TOPIC:
                    if list(msg.name[:len(CONTROLLER_SIGNALS)]) != list(CONTROLLER_SIGNALS):
                        raise BagError(f'{bag}: {STATE_TOPIC} has other fields than '
                                       'asrc_controller publishes')
                    states[stamp] = list(msg.position[:len(CONTROLLER_SIGNALS)])
                else:
                    p = msg.pose.pose
                    truth[stamp] = (p.position.x, p.position.y,
                                    yaw_from_quaternion(p.orientation.z, p.orientation.w))
        except Rosbag2Error as exc:
            raise BagError(f'{bag}: truncated or damaged ({exc}); try asrc_recover') from None
    finally:
        reader_cm.__exit__(None, None, None)
    if not states:
        raise BagError(f'{bag}: {STATE_TOPIC} has no messages')
    result = result_from_samples(states, truth, plant or PlantParams())
    result.metrics['bag'] = str(bag)  # type: ignore[assignment]
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``asrc_analyze``."""
    ap = argparse.ArgumentParser(prog='asrc_analyze', description=__doc__.splitlines()[1])
    ap.add_argument('bags', nargs='+', type=Path, metavar='BAG')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    results, failed = {}, False
    for bag in args.bags:
        try:
            results[str(bag)] = analyze_bag(bag).metrics
        except BagError as exc:
            fail('asrc_analyze', str(exc))
            failed = True
    if args.json:
        print(json.dumps(results, sort_keys=True))
    elif results:
        print(f"{'bag':40s} {'RMS E_p [m]':>12s} {'max E_p [m]':>12s} {'RMS |tau|':>10s} "
              f"{'chatter/s':>10s}")
        for name, m in results.items():
            print(f"{name:40s} {m['rms_ep_m']:12.4f} {m['max_ep_m']:12.4f} "
                  f"{m['rms_tau_nm']:10.2f} {m['chatter_hz']:10.2f}")
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
