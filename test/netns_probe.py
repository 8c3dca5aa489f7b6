"""
A probe beside the controller in its network namespace.

Every /wheel_torques command it sees, one JSON line each, ``[monotonic time, tau_r, tau_l]`` (the
clock all namespaces share).

    python test/netns_probe.py OUT.jsonl          # until SIGINT
"""

import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray


def main() -> int:
    rclpy.init()
    node = rclpy.create_node('netns_probe')
    out = open(sys.argv[1], 'w', buffering=1)
    node.create_subscription(
        Float64MultiArray, 'wheel_torques',
        lambda m: out.write(json.dumps([time.monotonic(), *m.data]) + '\n'),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        out.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
