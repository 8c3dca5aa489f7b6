"""
The ``asrc_player`` node.

Publishes a bag's raw CDR messages on their recorded timing, with ``/clock``, both on the
bag time the command line found (the log time, or the stamps' time of a simulated run). The
command line (options, checks, the bag time, the summary line) is :mod:`asrc_ros.cli.player`;
this is the node it runs.
"""

from __future__ import annotations

import time
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ..contract import CLOCK
from .common import msg_class

__all__ = ['AsrcPlayer', 'qos_of']

TRANSIENT_DEPTH = 1000          # HISTORY_QOS depth: a late reader still gets the history
VOLATILE_DEPTH = 10             # the run's nodes' (and rmw's) depth of a volatile topic


def qos_of(conn) -> Any:
    """Return the QoS to republish ``conn`` with, from what its recorded publishers offered."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosReliability

    offered = list(getattr(conn.ext, 'offered_qos_profiles', None) or [])
    best_effort = bool(offered) and all(q.reliability == QosReliability.BEST_EFFORT
                                        for q in offered)
    transient = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL
                                      for q in offered)
    depth = max([q.depth for q in offered] + [0])   # the graph reports 0: not recorded
    if depth <= 0:
        depth = TRANSIENT_DEPTH if transient else VOLATILE_DEPTH
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


class AsrcPlayer(Node):
    """Publishes a bag's messages on time; see the module docstring."""

    def __init__(self, reader, conns: list, opts, flush_timeout: float) -> None:
        super().__init__('asrc_player')
        self._flush_timeout = flush_timeout
        self._reader, self._conns, self._opts = reader, conns, opts
        self._pubs = {c.id: self.create_publisher(msg_class(c.msgtype), c.topic, qos_of(c))
                      for c in conns}
        self._clock_pub = self.create_publisher(
            Clock, CLOCK.name, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        ) if opts.clock else None
        self._clock_msg = Clock()
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)
        self._timeline = opts.timeline
        self.start_ns = self._timeline.play_ns(reader.start_time) + opts.start_offset_ns
        if self._timeline.stamps:
            self.get_logger().info(f'bag time and /clock: {self._timeline.source}')
        self.published = 0
        self.clocks = 0
        self.passes = 0
        self.bag_ns = 0                   # bag time covered, summed over passes
        self._last_clock = -1

    # -- time -----------------------------------------------------------------------

    def _ok(self) -> bool:
        return rclpy.ok(context=self.context)

    def _sleep_until(self, deadline_ns: int) -> bool:
        """Spin (parameter services, signals) until ``deadline_ns`` of time.monotonic_ns.

        False if ROS shut down meanwhile.
        """
        while self._ok():
            left = deadline_ns - time.monotonic_ns()
            if left <= 0:
                return True
            self._executor.spin_once(timeout_sec=min(left * 1e-9, 0.1))
        return False

    def _publish_clock(self, t_ns: int) -> None:
        if self._clock_pub is None or t_ns <= self._last_clock:
            return
        self._last_clock = t_ns
        stamp = self._clock_msg.clock
        stamp.sec, stamp.nanosec = divmod(t_ns, 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)
        self.clocks += 1

    # -- playing --------------------------------------------------------------------

    def wait_for_subscribers(self) -> bool:
        """Spin until the played topics and /clock have enough subscriptions.

        That is ``wait_for_subscribers`` subscriptions in all.
        """
        want = self._opts.wait_for_subscribers
        if want <= 0:
            return True
        self.get_logger().info(f'waiting for {want} subscription(s) on the played topics'
                               f'{" and /clock" if self._clock_pub else ""}')
        pubs = [p for p in (*self._pubs.values(), self._clock_pub) if p is not None]
        while self._ok():
            if sum(p.get_subscription_count() for p in pubs) >= want:
                return True
            self._executor.spin_once(timeout_sec=0.02)
        return False

    def play_pass(self) -> bool:
        """Play the bag once from the start offset; False if stopped before its end."""
        opts = self._opts
        if self.passes and opts.clock:
            self.get_logger().info(f'loop {self.passes + 1}: /clock jumps back to '
                                   f'{self.start_ns * 1e-9:.3f} s')
        self.passes += 1
        self._last_clock = -1
        wall0 = time.monotonic_ns()

        def wall(t_ns: int) -> int:
            return wall0 + int((t_ns - self.start_ns) / opts.rate)

        tick = self.start_ns
        last = self.start_ns
        play_ns = self._timeline.play_ns
        first = self._timeline.first_log_ns(self.start_ns, self._reader.start_time)
        for conn, log_ns, raw in self._reader.messages(connections=self._conns, start=first):
            t_ns = play_ns(log_ns)
            if t_ns < self.start_ns:
                continue
            while opts.clock and tick < t_ns:
                if not self._sleep_until(wall(tick)):
                    return False
                self._publish_clock(tick)
                tick += opts.clock_period_ns
            if not self._sleep_until(wall(t_ns)):
                return False
            self._publish_clock(t_ns)
            self._pubs[conn.id].publish(bytes(raw))
            self.published += 1
            self.bag_ns += t_ns - last
            last = t_ns
        return True

    def flush(self) -> None:
        """Wait (bounded) until every subscriber has acknowledged what was published.

        So the last messages are not lost with the publishers.
        """
        from rclpy.duration import Duration

        deadline = time.monotonic() + self._flush_timeout
        for pub in (*self._pubs.values(), self._clock_pub):
            left = deadline - time.monotonic()
            if pub is not None and self._ok() and left > 0.0:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
