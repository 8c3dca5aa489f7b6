"""
``asrc_recorder``: record a run's topics to a rosbag2 bag (MCAP storage) with rosbags.

Subscribes to each topic in ``topics`` as *serialized* messages (no deserialization on the
hot path) and writes them with ``rosbags.rosbag2.Writer``: a directory with ``metadata.yaml``
and one ``.mcap`` file, ``ros2msg`` schemas, ``cdr`` encoding, the publishers' offered QoS
recorded per connection, optional zstd chunk compression (the only chunk compression rosbags
writes). A topic is subscribed once a publisher for it is seen, with a QoS that matches what
it offers (transient-local publishers hand over their history).

On SIGINT/SIGTERM the bag is finalized with every message received. After SIGKILL the
``.mcap`` lacks its summary; ``asrc_recover BAG`` rebuilds a readable bag from every complete
chunk.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor

from .common import spin_node

__all__ = ['AsrcRecorder', 'main', 'RUN_TOPICS', 'to_rosbags_qos']

#: the topics of a run and their types
RUN_TOPICS: dict[str, str] = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/wheel_torques': 'std_msgs/msg/Float64MultiArray',
    '/asrc_controller/state': 'sensor_msgs/msg/JointState',
    '/asrc_controller/desired': 'sensor_msgs/msg/JointState',
    '/odom': 'nav_msgs/msg/Odometry',
    '/ground_truth': 'nav_msgs/msg/Odometry',
    '/asrc_simulator/payload': 'sensor_msgs/msg/JointState',
}


def _msg_class(msgtype: str):
    pkg, _, name = msgtype.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[name])
    return getattr(module, name)


def to_rosbags_qos(profile):
    """An rclpy QoSProfile as rosbags' ``Qos`` record (what metadata.yaml stores)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def duration(d):
        ns = d.nanoseconds if hasattr(d, 'nanoseconds') else 0
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)),
               durability=QosDurability(int(profile.durability)),
               deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
               liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=duration(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class AsrcRecorder(Node):
    """The recorder node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('asrc_recorder')
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
        from rosbags.typesys import Stores, get_typestore

        bag = self.declare_parameter('bag', '', ParameterDescriptor(
            description='Bag directory to create; empty: bags/run-<local time>.',
            read_only=True)).value
        topics = self.declare_parameter('topics', list(RUN_TOPICS), ParameterDescriptor(
            description='Topics to record (types: the run topics are known, others are '
                        'looked up in the graph).', read_only=True)).value
        compression = self.declare_parameter('compression', 'none', ParameterDescriptor(
            description='none | zstd (MCAP chunk compression).', read_only=True)).value
        if compression not in ('none', 'zstd'):
            raise ValueError(f"compression = {compression!r}: must be 'none' or 'zstd'")
        self.path = Path(bag or f'bags/run-{time.strftime("%Y%m%d-%H%M%S")}')
        if self.path.exists():
            raise ValueError(f'bag = {str(self.path)!r}: exists already, not overwriting')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._wanted = [t if t.startswith('/') else f'/{t}' for t in topics]
        self._subs: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.create_timer(0.05, self._discover)
        self._discover()
        self.get_logger().info(f'recording {len(self._wanted)} topics to {self.path}')

    def _discover(self) -> None:
        """Subscribe to every wanted topic that now has a publisher."""
        for topic in self._wanted:
            if topic in self._subs:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = RUN_TOPICS.get(topic) or infos[0].topic_type
            offered = [to_rosbags_qos(info.qos_profile) for info in infos]
            transient = all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                            for info in infos)
            reliable = all(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for info in infos)
            # KEEP_ALL: a burst the executor cannot follow at once waits in the reader instead
            # of overwriting older samples (KEEP_LAST drops them even when reliable)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL, depth=1000,
                reliability=ReliabilityPolicy.RELIABLE if reliable else
                ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else
                DurabilityPolicy.VOLATILE)
            conn = self._writer.add_connection(topic, msgtype, typestore=self._typestore,
                                               offered_qos_profiles=offered)
            write = self._writer.write
            counts = self.counts
            counts[topic] = 0

            def on_message(data: bytes, conn=conn, topic=topic) -> None:
                write(conn, time.time_ns(), data)
                counts[topic] += 1
            self._subs[topic] = self.create_subscription(_msg_class(msgtype), topic,
                                                         on_message, qos, raw=True)

    def destroy_node(self) -> None:
        """Finalize the bag (summary, metadata.yaml), then destroy the node."""
        try:
            self._writer.close()
            total = sum(self.counts.values())
            self.get_logger().info(f'{self.path}: {total} messages on '
                                   f'{len(self.counts)} topics')
        finally:
            super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``asrc_recorder``."""
    return spin_node('asrc_recorder', AsrcRecorder, args)


if __name__ == '__main__':
    sys.exit(main())
