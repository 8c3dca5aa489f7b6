"""
``asrc_controller``: the ASRC / ASMC / PID law as a ROS 2 node.

Subscribes ``joint_states`` (sensor_msgs/JointState; wheels read by joint *name*), publishes
``wheel_torques`` (std_msgs/Float64MultiArray, ``[tau_r, tau_l]`` in the paper's units; the
label of its one layout dimension, ``wheel <sec>.<nanosec>``, names the JointState stamp the
command answers, ``wheel`` alone for a watchdog or disabled zero) once
per arriving JointState (``publish_on: joint_state``, the default) or from a timer at
``rate_hz`` on the node clock (``publish_on: timer``). Every gain is a ROS parameter; live
changes are validated by the core and take effect at the next sample. A JointState repeated
exactly (the stamp and positions of the sample last answered, as the lockstep simulator resends
one that may have been lost) gets the same command again and does not advance the law.

Also publishes ``~/state`` (sensor_msgs/JointState: ``name`` = the signals of
``asrc_ros.core.experiment.CONTROLLER_SIGNALS`` and counters, ``position`` = their values) and
``~/desired`` (sensor_msgs/JointState: the desired wheel angles and rates); serves ``~/reset``
(std_srvs/Trigger: initial adaptive gains) and ``~/enable`` (std_srvs/SetBool).
"""

from __future__ import annotations

import math
import sys

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool, Trigger

from ..core.errors import AsrcError
from ..core.experiment import CONTROLLER_SIGNALS, Controller
from ..core.sampling import Rejected, WheelSampler, stamp_label
from ..core.schema import CONTROLLER
from .common import (HISTORY_QOS, accept, declare_schema, merge_parameters, reject,
                     schema_values, spin_node)

__all__ = ['AsrcController', 'main', 'STATE_NAMES']

#: names in ``~/state``: the sample's signals, then the node's counters
STATE_NAMES: tuple[str, ...] = CONTROLLER_SIGNALS + ('enabled', 'rejected_samples',
                                                     'stale')


class AsrcController(Node):
    """The controller node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('asrc_controller')
        declare_schema(self, CONTROLLER)
        self._specs = {s.name: s for s in CONTROLLER}
        self._values = schema_values(self, CONTROLLER)
        self._ctrl = Controller(self._values)          # raises on a bad start-up value
        self._pending: Controller | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._sampler = WheelSampler(self._values['right_wheel_joint'],
                                     self._values['left_wheel_joint'])
        self._enabled = True
        self._rejected = 0
        self._stale = False
        self._t0: float | None = None                  # stamp of the first sample
        self._latest: tuple[float, tuple[float, float], tuple[float, float]] | None = None
        self._last_valid = self.get_clock().now()
        self._sensor_timeout = float(self._values['sensor_timeout'])

        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._torque_pub = self.create_publisher(Float64MultiArray, 'wheel_torques', qos)
        # the state keeps its last samples for a late reader (a recorder matching a moment
        # after the first sample); volatile readers connect as usual
        self._state_pub = self.create_publisher(JointState, '~/state', HISTORY_QOS)
        self._desired_pub = self.create_publisher(JointState, '~/desired', HISTORY_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, qos)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/enable', self._on_enable)

        self._torque_msg = Float64MultiArray()
        self._torque_msg.layout.dim = [MultiArrayDimension(label='wheel', size=2, stride=2)]
        self._answer: Float64MultiArray | None = None   # the last command answering a sample
        self._state_msg = JointState(name=list(STATE_NAMES))
        self._desired_msg = JointState(name=list(self._sampler.joints))

        period = self._ctrl.period
        self._timer_mode = self._values['publish_on'] == 'timer'
        if self._timer_mode:
            self.create_timer(period, self._on_timer)
        self.create_timer(period, self._on_watchdog)
        self.get_logger().info(
            f"{self._ctrl.law.kind} on '{self._sampler.joints[0]}', '{self._sampler.joints[1]}', "
            f"{1.0 / period:g} Hz, publishing on "
            f"{'a timer' if self._timer_mode else 'each JointState'}")

    # -- parameters ---------------------------------------------------------------------

    def _on_set_parameters(self, params):
        candidate, reason = merge_parameters(self._specs, self._values, params)
        if reason:
            return reject(reason)
        try:
            new = Controller(candidate)
            if new.law.kind != self._ctrl.law.kind:
                return reject('controller is read-only')
            for name in self._ctrl.law.FIXED:
                if getattr(new.law.params, name) != getattr(self._ctrl.law.params, name):
                    return reject(f'{name} cannot change while running')
        except AsrcError as exc:
            return reject(str(exc))
        timeout = candidate['sensor_timeout']
        if not timeout > 0.0:
            return reject(f'sensor_timeout = {timeout}: must be > 0')
        self._values = candidate
        self._pending = new
        self._sensor_timeout = float(timeout)
        return accept()

    # -- input ----------------------------------------------------------------------------

    def _is_repeat(self, msg: JointState) -> bool:
        """``msg`` is the sample the last command answered, sent again."""
        return not self._timer_mode and self._sampler.is_repeat(
            msg, self._answer.layout.dim[0].label if self._answer is not None else None)

    def _on_joint_state(self, msg: JointState) -> None:
        if self._is_repeat(msg):
            self._last_valid = self.get_clock().now()       # the sensor is alive
            self._torque_pub.publish(self._answer)          # the same answer, law untouched
            return
        try:
            stamp, q, q_dot = self._sampler.parse(msg)
        except Rejected as exc:
            self._rejected += 1
            self.get_logger().warn(f'ignoring joint_states sample: {exc}',
                                   throttle_duration_sec=2.0)
            return
        self._last_valid = self.get_clock().now()
        if self._stale:
            self._stale = False
            self.get_logger().info('joint_states back: commanding again')
        if self._t0 is None:
            self._t0 = stamp
        sample = (stamp - self._t0, q, q_dot)
        if self._timer_mode:
            self._latest = sample
        else:
            self._command(*sample, stamp=msg.header.stamp)

    def _on_timer(self) -> None:
        if self._latest is not None and not self._stale:
            sample, self._latest = self._latest, None
            self._command(*sample, stamp=self.get_clock().now().to_msg())

    def _on_watchdog(self) -> None:
        age = (self.get_clock().now() - self._last_valid).nanoseconds * 1e-9
        if age > self._sensor_timeout:
            if not self._stale:
                self._stale = True
            self.get_logger().warn(f'no valid joint_states for {age:.2f} s '
                                   f'(sensor_timeout {self._sensor_timeout:g} s): zero torque',
                                   throttle_duration_sec=2.0)
            self._publish_torque(0.0, 0.0)

    # -- output ---------------------------------------------------------------------------

    def _command(self, t: float, q, q_dot, *, stamp) -> None:
        if self._pending is not None:
            self._ctrl.update_from(self._pending)
            self._pending = None
        if not self._enabled:
            self._publish_torque(0.0, 0.0)
            return
        try:
            tau = self._ctrl.compute(t, q, q_dot)
        except AsrcError as exc:
            self._rejected += 1
            self.get_logger().warn(f'sample refused by the law: {exc}', throttle_duration_sec=2.0)
            return
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            self._rejected += 1
            self.get_logger().error(f'non-finite torque {tau} not published; zero instead',
                                    throttle_duration_sec=2.0)
            tau = [0.0, 0.0]
        self._publish_torque(tau[0], tau[1], answers=stamp)
        record = self._ctrl.record()
        state = self._state_msg
        state.header.stamp = stamp
        state.position = record + [float(self._enabled), float(self._rejected),
                                   float(self._stale)]
        self._state_pub.publish(state)
        desired = self._desired_msg
        desired.header.stamp = stamp
        desired.position = [record[1], record[2]]
        desired.velocity = [record[3], record[4]]
        self._desired_pub.publish(desired)

    def _publish_torque(self, tau_r: float, tau_l: float, answers=None) -> None:
        # layout.dim[0].label names the JointState stamp this command answers ('wheel' alone
        # for a zero command of the watchdog or while disabled); lockstep matches on it
        self._torque_msg.layout.dim[0].label = 'wheel' if answers is None else \
            stamp_label(answers)
        self._torque_msg.data = [tau_r, tau_l]
        self._torque_pub.publish(self._torque_msg)
        if answers is not None:             # kept apart: a watchdog zero must not overwrite it
            self._answer = Float64MultiArray(data=[tau_r, tau_l])
            self._answer.layout.dim = [MultiArrayDimension(
                label=self._torque_msg.layout.dim[0].label, size=2, stride=2)]

    # -- services -------------------------------------------------------------------------

    def _on_reset(self, request, response):
        self._ctrl.law.reset()
        response.success = True
        response.message = f'{self._ctrl.law.kind}: adaptive state back to its initial values'
        self.get_logger().info(response.message)
        return response

    def _on_enable(self, request, response):
        self._enabled = bool(request.data)
        if not self._enabled:
            self._publish_torque(0.0, 0.0)
        response.success = True
        response.message = 'enabled' if self._enabled else 'disabled: zero torque'
        self.get_logger().info(response.message)
        return response


def main(args=None) -> int:
    """Entry point of ``asrc_controller`` (``ros2 run asrc_ros asrc_controller``)."""
    return spin_node('asrc_controller', AsrcController, args)


if __name__ == '__main__':
    sys.exit(main())
