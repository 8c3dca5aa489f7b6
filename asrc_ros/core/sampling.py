"""
Reading wheel samples out of JointState-like messages, as ``asrc_controller`` does.

One implementation for the node and for the offline what-if replay (``asrc_whatif``), so both
refuse the same samples for the same reasons and answer a repeated sample the same way. A
message is anything with ``name``, ``position``, ``velocity`` and ``header.stamp.sec`` /
``.nanosec`` (an rclpy or a rosbags sensor_msgs/JointState); no ROS import here.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ['Rejected', 'WheelSampler', 'stamp_to_sec', 'stamp_label']


class Rejected(Exception):
    """A sample the controller refuses; the message says why."""


def stamp_to_sec(stamp: Any) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_label(stamp: Any) -> str:
    """The layout label of a command answering the sample stamped ``stamp``."""
    return f'wheel {stamp.sec}.{stamp.nanosec:09d}'


class WheelSampler:
    """
    The two wheels of a JointState, by joint name, with the checks of the controller node.

    ``parse(msg)`` returns ``(stamp, q, q_dot)`` or raises :class:`Rejected`: a missing joint,
    mismatched lengths, non-finite values, a stamp not after the last accepted one; without
    velocities ``q_dot`` is differenced from the last accepted sample. ``is_repeat(msg,
    answered)`` says whether ``msg`` is the sample last accepted, sent again (same stamp, the
    ``answered`` label, same positions).
    """

    def __init__(self, right_joint: str, left_joint: str) -> None:
        self.joints = (right_joint, left_joint)
        self.last: tuple[float, tuple[float, float]] | None = None     # (stamp, q)

    def _wheels(self, msg) -> tuple[int, int]:
        names = list(msg.name)
        try:
            return names.index(self.joints[0]), names.index(self.joints[1])
        except ValueError:
            raise Rejected(f'missing joint: need {list(self.joints)}, got {names}') from None

    def parse(self, msg) -> tuple[float, tuple[float, float], tuple[float, float]]:
        i_r, i_l = self._wheels(msg)
        n = len(msg.name)
        if len(msg.position) != n:
            raise Rejected(f'{len(msg.position)} positions for {n} names')
        q = (float(msg.position[i_r]), float(msg.position[i_l]))
        if not (math.isfinite(q[0]) and math.isfinite(q[1])):
            raise Rejected(f'position not finite: {list(q)}')
        stamp = stamp_to_sec(msg.header.stamp)
        if self.last is not None and stamp <= self.last[0]:
            raise Rejected(f'stamp {stamp:.9f} s is not after the last one, '
                           f'{self.last[0]:.9f} s')
        if len(msg.velocity) == n:
            q_dot = (float(msg.velocity[i_r]), float(msg.velocity[i_l]))
            if not (math.isfinite(q_dot[0]) and math.isfinite(q_dot[1])):
                raise Rejected(f'velocity not finite: {list(q_dot)}')
        elif len(msg.velocity) == 0:
            if self.last is None:
                self.last = (stamp, q)
                raise Rejected('no velocity and no earlier sample to difference')
            dt = stamp - self.last[0]
            q_dot = ((q[0] - self.last[1][0]) / dt, (q[1] - self.last[1][1]) / dt)
        else:
            raise Rejected(f'{len(msg.velocity)} velocities for {n} names')
        self.last = (stamp, q)
        return stamp, q, q_dot

    def is_repeat(self, msg, answered: str | None) -> bool:
        if self.last is None or answered is None or answered != stamp_label(msg.header.stamp):
            return False
        try:
            i_r, i_l = self._wheels(msg)
            return (msg.position[i_r], msg.position[i_l]) == self.last[1]
        except (Rejected, IndexError):
            return False
