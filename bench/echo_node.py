"""
A bare rclpy echo between two processes: the floor for the controller's latency.

Subscribes ``joint_states`` and at once publishes ``wheel_torques`` answering it (the same
message types, QoS and stamp label as ``asrc_controller``), computing nothing.
"""

from __future__ import annotations

import sys

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

sys.path.insert(0, __file__.rsplit('/', 2)[0])

from asrc_ros.nodes.common import spin_node  # noqa: E402


class Echo(Node):
    """JointState in, Float64MultiArray out."""

    def __init__(self) -> None:
        super().__init__('asrc_echo')
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(Float64MultiArray, 'wheel_torques', qos)
        self._msg = Float64MultiArray()
        self._msg.layout.dim = [MultiArrayDimension(label='wheel', size=2, stride=2)]
        self.create_subscription(JointState, 'joint_states', self._on, qos)

    def _on(self, msg: JointState) -> None:
        s = msg.header.stamp
        self._msg.layout.dim[0].label = f'wheel {s.sec}.{s.nanosec:09d}'
        self._msg.data = [0.0, 0.0]
        self._pub.publish(self._msg)


if __name__ == '__main__':
    sys.exit(spin_node('asrc_echo', Echo))
