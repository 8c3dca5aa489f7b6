"""
``asrc_player BAG``: play a recorded bag back on ROS 2 topics, with its original timing.

Examples
--------
::

    asrc_player bags/run-20250101-120000                  # as recorded, with /clock
    asrc_player BAG --rate 2 --topics /joint_states /ground_truth
    asrc_player BAG --start-offset 30 --loop
    ros2 run asrc_ros asrc_controller --ros-args -p use_sim_time:=true   # follows /clock

Each message is published as the raw CDR bytes stored in the bag (no deserialization), on a
publisher of its recorded type with the QoS its recorded publishers offered: reliable unless
they all were best effort, transient-local if they all were. The graph does not report a
depth, so transient-local topics keep 1000 samples (the run's ``HISTORY_QOS``: a late reader
still gets them), volatile ones 10 (the run's nodes' depth). Timing follows the bag time: the
message at bag time ``t`` goes out at ``start_wall + (t - t_bag_start - start_offset) / rate``;
a player that falls behind publishes at once and catches up.

The bag time is the bag's log time (the recorder's receive time), unless the bag's stamps are
simulated time (lockstep or ``publish_clock`` in the recorded simulator parameters; without
recorded parameters, stamps more than a minute from their log times): then it is the time of
the stamps, the log time mapped onto the stamps of a reference topic (the recorded
``/clock``, else ``.../joint_states``, else any stamped topic), interpolated between them and
held before the first and after the last. A 60 s lockstep run recorded in 9 s plays in 60 s
at rate 1, each message when ``/clock`` reaches its stamp.

``/clock`` (rosgraph_msgs/Clock, on unless ``--no-clock``) carries the bag time: once
every ``1 / clock_hz`` seconds of bag time (100 Hz by default, so ``clock_hz * rate`` per
wall second) and just before each message, never backwards within a pass; a node started
with ``use_sim_time:=true`` follows it and sees the times of the messages' stamps. A
``/clock`` recorded in the bag is not played then (``--no-clock`` plays it as any topic).
With ``--loop`` each pass starts again at the start offset and ``/clock`` jumps back to that
time, which is logged; rclpy and rclcpp nodes with ``use_sim_time`` take a backward jump by
resetting their timers.

Topics whose message types are not installed here (the live view's derived channels in a
recorded bag: ``asrc_ros/msg/Tracking`` ..., ``foxglove_msgs``) are left out, in one line;
naming one in ``--topics`` is an error.

``--wait-for-subscribers N`` holds the first message until the played topics and ``/clock``
have N subscriptions in all (a test's or a controller's), so nothing is published into the
void. After the last message the player waits until every subscriber has acknowledged what
it got, at most 0.5 s (rmw_fastrtps sends in ``publish()``; a reader may acknowledge only at
the writer's next 3-s heartbeat), then prints one line: how many messages went out, and how
many bag and wall seconds the playing took. SIGINT/SIGTERM stop it at once, with that line.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..bagio import BagError, open_bag
from ..contract import CLOCK
from .common import fail

__all__ = ['main', 'open_bag', 'BagError', 'PlayOptions', 'Timeline', 'timeline_of']

PROG = 'asrc_player'
FLUSH_TIMEOUT = 0.5             # s; readers often acknowledge only on the 3-s heartbeat
FAR_NS = 60 * 10 ** 9           # stamps this far from their log times are not the wall clock
PROBE = 20                      # messages whose stamps tell a bag without parameters


class Timeline:
    """
    The bag time the player plays on, from the log times.

    The log time itself (no pairs), or the stamps' time: ``(log_ns, stamp_ns)`` pairs of a
    reference topic, the log time interpolated between them and held before the first and
    after the last.
    """

    def __init__(self, log_ns=None, stamp_ns=None, source: str = '') -> None:
        self.source = source            #: what the bag time is, for the log ('' = log time)
        self._x = self._y = None
        if log_ns is None or not len(log_ns):
            return
        x = np.asarray(log_ns, dtype=np.int64)
        y = np.maximum.accumulate(np.asarray(stamp_ns, dtype=np.int64))   # never backwards
        last = np.r_[x[1:] != x[:-1], True]          # one pair per log time: its last stamp
        self._x0, self._y0 = int(x[0]), int(y[0])
        # relative to the first pair: exact in float64 for 100 days
        self._x = (x[last] - self._x0).astype(float)
        self._y = (y[last] - self._y0).astype(float)

    @property
    def stamps(self) -> bool:
        """True when the bag time is the stamps' time, not the log time."""
        return self._x is not None

    def play_ns(self, log_ns: int) -> int:
        """Return the bag time of the log time ``log_ns``."""
        if self._x is None:
            return log_ns
        return self._y0 + int(round(float(np.interp(log_ns - self._x0, self._x, self._y))))

    def first_log_ns(self, play_ns: int, start_ns: int) -> int:
        """Return a log time at or before the first one whose bag time is ``play_ns`` or later.

        ``start_ns`` (the bag's first log time) when every message may be.
        """
        if self._x is None:
            return play_ns
        k = int(np.searchsorted(self._y, play_ns - self._y0, side='left'))
        return start_ns if k == 0 else self._x0 + int(self._x[k - 1])


def _recorded_sim_time(bag: Path) -> bool | None:
    """Whether the recorded simulator stamped in simulated time; None if not recorded."""
    from ..analysis.bag import read_metadata, recorded_params
    try:
        params = recorded_params(read_metadata(bag))
    except Exception:  # noqa: BLE001 - unreadable parameters: told by the stamps instead
        return None
    for node, values in params.items():
        if node.rsplit('/', 1)[-1] == 'asrc_simulator' and \
                {'lockstep', 'publish_clock'} & set(values):
            return bool(values.get('lockstep')) or bool(values.get('publish_clock'))
    return None


def _stamp_pairs(reader, conn, limit: int = 0) -> tuple[np.ndarray, np.ndarray] | None:
    """Return the log times and stamps [ns] of ``conn``'s messages (the first ``limit``).

    None when its messages start with no stamp (a Header or a Clock) in little-endian CDR.
    """
    logs: list[int] = []
    stamps: list[int] = []
    for _, t_ns, raw in reader.messages(connections=[conn]):
        raw = bytes(raw)
        # the stamp (int32 sec, uint32 nanosec) right after the 4-byte CDR header
        stamp = int.from_bytes(raw[4:8], 'little', signed=True) * 10 ** 9 + \
            int.from_bytes(raw[8:12], 'little')
        if not logs:
            msg = reader.deserialize(raw, conn.msgtype)
            first = getattr(msg, 'clock', None) or \
                getattr(getattr(msg, 'header', None), 'stamp', None)
            if first is None or raw[:2] != b'\x00\x01' or \
                    stamp != first.sec * 10 ** 9 + first.nanosec:
                return None
        logs.append(t_ns)
        stamps.append(stamp)
        if len(logs) == limit:
            break
    return (np.array(logs, dtype=np.int64), np.array(stamps, dtype=np.int64)) if logs else None


def _references(reader) -> list:
    """Return the connections that may carry the bag's time base, the likeliest first."""
    conns = sorted(reader.connections, key=lambda c: (-c.msgcount, c.topic))
    return [c for c in conns if c.topic == CLOCK.name] + \
        [c for c in conns if c.topic.rsplit('/', 1)[-1] == 'joint_states'] + \
        [c for c in conns if c.topic != CLOCK.name and
         c.topic.rsplit('/', 1)[-1] != 'joint_states']


def timeline_of(reader, bag: Path) -> Timeline:
    """
    Return the time to play ``bag`` on: its stamps' when they are simulated time, else its log's.

    Simulated: lockstep or publish_clock in the recorded simulator parameters, or, without
    them, stamps more than FAR_NS from the log times of their first PROBE messages.
    """
    sim = _recorded_sim_time(bag)
    if sim is False:
        return Timeline()
    for conn in _references(reader):
        pairs = _stamp_pairs(reader, conn, limit=PROBE if sim is None else 0)
        if pairs is None:
            continue
        if sim is None:
            if np.median(np.abs(pairs[0] - pairs[1])) < FAR_NS:
                return Timeline()
            pairs = _stamp_pairs(reader, conn)
        why = 'recorded simulator parameters' if sim else 'stamps far from the log times'
        return Timeline(*pairs, source=f'the stamps of {conn.topic} ({why})')
    return Timeline()


@dataclass
class PlayOptions:
    """What ``asrc_player`` was asked to do (times in nanoseconds of bag time)."""

    rate: float = 1.0
    loop: bool = False
    start_offset_ns: int = 0
    clock: bool = True
    clock_period_ns: int = 10_000_000
    wait_for_subscribers: int = 0
    timeline: Timeline = field(default_factory=Timeline)


def select_connections(reader, topics: Sequence[str] | None, clock: bool) -> list:
    """Return the connections to play.

    ``topics`` (all by default), the bag's /clock left out if the player publishes its own.
    """
    have = sorted({c.topic for c in reader.connections})
    if topics:
        wanted = {t if t.startswith('/') else f'/{t}' for t in topics}
        unknown = sorted(wanted - set(have))
        if unknown:
            raise BagError(f"--topics {' '.join(unknown)}: not in the bag (its topics: "
                           f"{' '.join(have)})")
    else:
        wanted = set(have)
    if clock:
        wanted.discard(CLOCK.name)
    conns = [c for c in reader.connections if c.topic in wanted]
    if not conns:
        raise BagError(f'nothing to play but the bag\'s {CLOCK.name}, which the player '
                       'replaces by its own; give --no-clock to play it')
    playable, skipped = [], []
    for conn in conns:
        if conn.ext is not None and getattr(conn.ext, 'serialization_format', 'cdr') != 'cdr':
            raise BagError(f'{conn.topic}: serialization {conn.ext.serialization_format!r}, '
                           'only cdr is played')
        try:
            from ..nodes.common import msg_class
            msg_class(conn.msgtype)
        except (ImportError, AttributeError, ValueError):
            if topics:                           # asked for by name
                raise BagError(f'{conn.topic}: message type {conn.msgtype} is not installed '
                               '(leave the topic out with --topics)') from None
            skipped.append(conn)
            continue
        playable.append(conn)
    if skipped:
        # the live view's derived channels (asrc_ros/msg/..., foxglove_msgs) are for Foxglove
        print(f"{PROG}: not playing {' '.join(sorted({c.topic for c in skipped}))}: their "
              f"types ({', '.join(sorted({c.msgtype for c in skipped}))}) are not installed",
              file=sys.stderr)
    if not playable:
        raise BagError('nothing to play: no topic of the bag has a message type installed here')
    return playable


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[1].strip(),
                                 epilog='ROS arguments (remappings ...) go after --ros-args.')
    ap.add_argument('bag', type=Path, metavar='BAG', help='rosbag2 bag directory')
    ap.add_argument('--rate', type=float, default=1.0, metavar='R',
                    help='playback speed: 2 plays twice as fast (default 1)')
    ap.add_argument('--loop', action='store_true',
                    help='play again from the start offset until stopped')
    ap.add_argument('--topics', nargs='+', metavar='TOPIC',
                    help='play only these topics (default: every topic)')
    ap.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                    help='skip the first S seconds of the bag')
    ap.add_argument('--clock', action=argparse.BooleanOptionalAction, default=True,
                    help='publish /clock from the bag\'s log time (default on)')
    ap.add_argument('--clock-hz', type=float, default=100.0, metavar='HZ',
                    help='/clock messages per second of bag time, besides one per message '
                         '(default 100)')
    ap.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                    help='start once the played topics and /clock have N subscriptions in '
                         'all (default 0: at once)')
    return ap


def _check_options(args: argparse.Namespace) -> str | None:
    """Return a reason the options cannot be played, else None."""
    if not (math.isfinite(args.rate) and args.rate > 0.0):
        return f'--rate {args.rate:g}: must be a finite number > 0'
    if not (math.isfinite(args.start_offset) and args.start_offset >= 0.0):
        return f'--start-offset {args.start_offset:g}: must be a number of seconds >= 0'
    if not (math.isfinite(args.clock_hz) and args.clock_hz > 0.0):
        return f'--clock-hz {args.clock_hz:g}: must be a finite number > 0'
    if args.wait_for_subscribers < 0:
        return f'--wait-for-subscribers {args.wait_for_subscribers}: must be >= 0'
    return None


def _prepare(args: argparse.Namespace, reader) -> tuple[list, PlayOptions]:
    """Return the connections to play and the options, checked against the bag."""
    conns = select_connections(reader, args.topics, args.clock)
    timeline = timeline_of(reader, args.bag)
    offset_ns = int(round(args.start_offset * 1e9))
    start_ns = timeline.play_ns(reader.start_time)
    length_ns = timeline.play_ns(reader.end_time - 1) - start_ns
    if offset_ns > length_ns:
        raise BagError(f'--start-offset {args.start_offset:g}: must be <= the bag\'s length, '
                       f'{length_ns * 1e-9:.3f} s')
    first = timeline.first_log_ns(start_ns + offset_ns, reader.start_time)
    if not any(timeline.play_ns(t_ns) >= start_ns + offset_ns
               for _, t_ns, _ in reader.messages(connections=conns, start=first)):
        raise BagError(f'--start-offset {args.start_offset:g}: no message of '
                       f"{' '.join(sorted({c.topic for c in conns}))} after it")
    return conns, PlayOptions(rate=args.rate, loop=args.loop, start_offset_ns=offset_ns,
                              clock=args.clock,
                              clock_period_ns=max(1, int(round(1e9 / args.clock_hz))),
                              wait_for_subscribers=args.wait_for_subscribers,
                              timeline=timeline)


def _play(reader, conns: list, opts: PlayOptions, ros_args: list[str]) -> str:
    """Run the player node until the bag ends (or forever with --loop); the summary line."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=ros_args)
    node = None
    stopped = False
    wall0 = time.monotonic()
    wall = None
    try:
        from ..nodes.player import AsrcPlayer
        node = AsrcPlayer(reader, conns, opts, FLUSH_TIMEOUT)
        if node.wait_for_subscribers():
            wall0 = time.monotonic()
            while node.play_pass() and opts.loop:
                pass
            wall = time.monotonic() - wall0
            node.flush()
        stopped = not rclpy.ok(context=node.context) or opts.loop
    except (KeyboardInterrupt, ExternalShutdownException):
        stopped = True
    except Exception:
        if node is None or rclpy.ok(context=node.context):
            raise
        stopped = True                          # the context went down under us: a stop
    finally:
        if wall is None:
            wall = time.monotonic() - wall0
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if node is None:
        return f'{PROG}: stopped before the node started'
    return _summary(node, len(conns), opts, wall, stopped)


def _summary(node, topics: int, opts: PlayOptions, wall: float, stopped: bool) -> str:
    """Return the one line printed at the end."""
    clock = f' and {node.clocks} on {CLOCK.name}' if opts.clock else ''
    passes = f' in {node.passes} passes' if node.passes > 1 else ''
    return (f'{PROG}: {node.published} messages on {topics} topic{"s" * (topics != 1)}'
            f'{clock}{passes}, {node.bag_ns * 1e-9:.3f} s of bag in {wall:.3f} s wall '
            f'(rate {opts.rate:g}){" (stopped)" if stopped else ""}')


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``asrc_player``."""
    from rclpy.utilities import remove_ros_args

    full = [PROG, *(sys.argv[1:] if argv is None else argv)]
    args = _parser().parse_args(remove_ros_args(full)[1:])
    reason = _check_options(args)
    if reason:
        return fail(PROG, reason)
    try:
        reader = open_bag(args.bag, PROG)
    except BagError as exc:
        return fail(PROG, str(exc))
    try:
        conns, opts = _prepare(args, reader)
        print(_play(reader, conns, opts, full), flush=True)
    except BagError as exc:
        return fail(PROG, str(exc))
    except KeyboardInterrupt:
        return 0
    finally:
        reader.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
