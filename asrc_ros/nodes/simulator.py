"""
``asrc_simulator``: a simulated plant of :mod:`asrc_ros.core.plants` as a ROS 2 node.

``plant`` picks it: ``pioneer3`` (the paper's robot, :mod:`asrc_ros.core.plant`, default) or
``arm2`` (a planar two-link arm, :mod:`asrc_ros.core.arm`), each with its parameters under its
name (``pioneer3.payload_mass``, ``arm2.link_masses`` ...). Subscribes ``wheel_torques``
(std_msgs/Float64MultiArray, one torque per joint in N m, the plant's joint order), holds the
last command for each period (zero after ``command_timeout``; the motors saturate at the
plant's ``torque_limit_nm``), and publishes at ``rate_hz``:

- ``joint_states`` (sensor_msgs/JointState): encoder angles, encoder rates, applied torques;
- ``~/payload`` (sensor_msgs/JointState: ``payload_on``, ``payload_mass``, ``payload_x``: the
  deck position, NaN for the arm's payload at the tip);

and for the mobile robot:

- ``odom`` (nav_msgs/Odometry): encoder odometry through eq. (S), as the robot reports it;
- ``ground_truth`` (nav_msgs/Odometry): where the robot really is (slip included);
- ``path/odom``, ``path/ground_truth`` and ``path/desired`` (nav_msgs/Path, at 1 Hz, one pose
  per 0.1 s, the last ``path_length``; the desired path integrates the controller's
  ``desired_joint_states`` wheel angles through eq. (S), as the metrics do);

and ``/clock`` (rosgraph_msgs/Clock) with ``publish_clock``: the domain's time source.

Topic names are relative (:mod:`asrc_ros.contract`), so a namespace moves the whole robot.

Free-running (default): a timer at ``rate_hz`` on the node clock steps the plant with the last
command, by the wall time elapsed since its last step, so the plant keeps the time its stamps
(the node clock) show even when the timer is late or cannot keep up (with ``publish_clock`` it
steps one period a tick and /clock tells the time). Waiting for a controller
(``wait_for_subscribers``, wall-clock stamps), the first JointState is sent again, unchanged,
every period until a command has arrived, and only then does the plant step: the controller's
writer can match this node's command reader seconds after this node's readers and writers
have matched its own (DDS discovery, one restart in six here: the robot stood 2.6 s while
the reference ran on, and tracked 3.9 rad off 3 s later), and it answers a repeated sample
again without advancing its law. After ``MATCH_WAIT`` (5 s) without one the plant steps
anyway, with a warning. Lockstep (``lockstep: true``): after
publishing the JointState of ``t_k`` the node waits for the command that answers it (matched on
the stamp in the command's layout label), steps to ``t_k+1`` and publishes again, so a run is
deterministic and as fast as the two processes allow. A JointState not answered within 0.2 s is
sent again (one published before the controller's reader matched this writer is dropped by DDS;
the controller answers a repeat with the same command); until the first answer the node waits
for as long as it takes, after it ``lockstep_timeout`` wall seconds without an answer apply
zero torque for that period. Stamps are simulated time in lockstep and with ``publish_clock``,
the node clock otherwise.

Serves ``~/reset`` (std_srvs/Trigger): the plant back at rest at its start state, time, payload
schedule, odometry and paths from the start. A step that would leave the plant's state not
finite is reported (once per episode, as an error) and undone, the wheels stopped where they
were: nothing that is not finite is ever published. Parameters are validated as a whole by
the core, the same way at start-up and live.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose as PoseMsg
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from .. import contract as c
from ..contract import stamp_label
from ..core.errors import AsrcError
from ..core.odometry import Odometry as WheelOdometry
from ..core.plant import PlantFault
from ..core.plants import make_plant
from ..core.schema import SIMULATOR
from .common import (MATCH_WAIT, QOS, WRITER_QOS, SchemaNames, accept, declare_schema,
                     merge_parameters, monitor_every, reject, schema_values, sec_to_stamp,
                     spin_node, unmatched, validated)
from .intra import sender, subscription
from .paths import SerializedPath

__all__ = ['AsrcSimulator', 'main']

LOCKSTEP_RESEND = 0.2      # wall seconds before an unanswered JointState is sent again
WAITING_SAID = 10.0        # wall seconds between two 'waiting for subscribers' lines


def _yaw_quaternion(msg, phi: float) -> None:
    msg.x = msg.y = 0.0
    msg.z, msg.w = math.sin(phi / 2.0), math.cos(phi / 2.0)


class AsrcSimulator(SchemaNames, Node):
    """The simulator node; see the module docstring."""

    SCHEMA = 'asrc_simulator'

    def __init__(self, **kwargs) -> None:
        super().__init__('asrc_simulator', **kwargs)     # kwargs: Node's (context, overrides)
        declare_schema(self, 'asrc_simulator')
        self._specs = {s.name: s for s in SIMULATOR}
        self._values = v = schema_values(self, 'asrc_simulator')
        config = validated('asrc_simulator', v)                # raises on a bad profile
        self._config = config.node
        self._plant = plant = make_plant(config.plant)
        self._n = n = len(plant.joints)
        self._zero = (0.0,) * n
        # the wire's joint orders (a ros2_control robot's): the JointState's names, each the
        # plant's joint or another at rest, and the command's entries
        listed = config.node.joint_state_names or plant.joints
        self._js_slots = None if tuple(listed) == tuple(plant.joints) else \
            [plant.joints.index(j) if j in plant.joints else None for j in listed]
        command = config.node.command_joints
        self._from_command = None if not command or tuple(command) == tuple(plant.joints) \
            else [command.index(j) for j in plant.joints]
        self._silent = False                  # commands stopped (said once per silence)
        self._waiting_said = 0.0              # when waiting for subscribers was last said
        self.exit_code: int | None = None     # set: the process ends (duration reached)
        # odometry, ground truth and paths are a mobile base's (the Pioneer's)
        self._mobile = plant.MOBILE
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._faulted = False                 # the last step was undone (logged once)
        self._reset_paths()

        self._period = 1.0 / v['rate_hz']
        self._lockstep = bool(v['lockstep'])
        self._sim_stamps = self._lockstep or bool(v['publish_clock'])
        self._n_max = int(round(v['duration'] / self._period)) if v['duration'] > 0 else None
        self._k = 0
        self._cmd = self._zero
        self._cmd_wall = -math.inf            # wall time the held command arrived
        self._awaiting: str | None = None     # lockstep: stamp label the next command answers
        self._published_wall = 0.0
        self._sent_wall = 0.0                 # lockstep: the awaited JointState last went out
        self._answered = False                # lockstep: a command has answered once
        self.resent = 0
        self.missed_commands = 0
        # free-running: periods stepped with the answer to the last JointState, and without
        self._cmd_label = ''
        self._js_label = ''
        self.answered_periods = 0
        self.late_periods = 0
        self.overrun_periods = 0              # ticks more than half a period late
        self._started = False
        self._done = False
        self._tick_wall = 0.0                 # free-running: when the plant last stepped
        # free-running, waiting for a controller: the first sample is held (sent again) until
        # a command has arrived, from this wall time on
        self._hold_since: float | None = None
        self._tick_at = 0.0                   # ... on the step timer's clock [s]
        self._tick_on_ros = False             # ... which was ROS time (a /clock)
        self._step_clock = self.get_clock()    # the timers' clock (use_sim_time switches it)
        self._gate_since = 0.0                # when the start conditions first held

        def pub(msg_type, topic):
            return self.create_publisher(msg_type, topic.name, WRITER_QOS[topic.qos])
        self._js_pub = pub(JointState, c.JOINT_STATES)
        self._send_js = sender(self, self._js_pub)             # linked in asrc_composed
        self._payload_pub = pub(JointState, c.PAYLOAD)
        self._recorded = [self._js_pub, self._payload_pub]
        if self._mobile:
            self._odom_pub = pub(Odometry, c.ODOM)
            self._truth_pub = pub(Odometry, c.GROUND_TRUTH)
            self._path_pubs = tuple(pub(Path, t) for t in c.PATHS)
            self._recorded += [self._odom_pub, self._truth_pub]
            self.create_subscription(JointState, c.DESIRED.name, self._on_desired,
                                     QOS[c.DESIRED.qos])
        # /clock only when asked: it is the one time source of a domain (two lockstep robots
        # must not both publish it)
        self._clock_pub = pub(Clock, c.CLOCK) if v['publish_clock'] else None
        command = c.command_topic(self._mobile)       # a mobile base's wheels, or joints
        self._word = c.label_of(command)
        self._cmd_sub = subscription(self, Float64MultiArray, command.name,
                                     self._on_command, QOS[command.qos])
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._diag_pub = pub(DiagnosticArray, c.DIAGNOSTICS)
        self.create_timer(1.0, self._publish_diagnostics)

        self._js = JointState(name=list(listed))
        self._payload_msg = JointState(name=['payload_on', 'payload_mass', 'payload_x'])
        self._odom_msg = Odometry()
        self._truth_msg = Odometry()
        for msg in (self._odom_msg, self._truth_msg):
            msg.header.frame_id = v['odom_frame']
            msg.child_frame_id = v['base_frame']
        self._path_length = int(v['path_length']) if self._mobile else 0
        # odometry, ground truth, desired: kept serialized (a Path of 600 poses took 2.6 ms
        # to convert and publish; joined bytes take 0.04 ms)
        self._paths = tuple(SerializedPath(v['odom_frame'], self._path_length)
                            for _ in range(3))
        self._path_every = max(1, int(round(0.1 / self._period)))
        self._monitor_every = m = monitor_every(v['rate_hz'], v['monitor_rate_hz'])
        # the paths' poses (0.1 s apart) and their publishing (1 s) on monitored periods
        self._path_every = m * max(1, round(self._path_every / m))
        self._path_publish_every = m * max(1, round(max(1, round(1.0 / self._period)) / m))

        self._start_timer = self.create_timer(0.01, self._maybe_start)
        if self._lockstep:
            self._step_timer = self.create_timer(0.05, self._lockstep_watchdog)
        else:
            self._step_timer = self.create_timer(self._period, self._tick)
        self.get_logger().info(
            f"{config.kind} at {v['rate_hz']:g} Hz, "
            f"{'lockstep' if self._lockstep else 'free-running'}, joints "
            f"{', '.join(plant.joints)}, commands on {self._cmd_sub.topic_name}"
            f"{', publishing /clock' if v['publish_clock'] else ''}, waiting for "
            f"{v['wait_for_subscribers']} subscriber(s) on {self._js_pub.topic_name}")

    # -- parameters ---------------------------------------------------------------------

    def _on_set_parameters(self, params):
        candidate = merge_parameters(self._specs, self._values, params)
        try:
            config = validated('asrc_simulator', candidate)
            self._plant.set_params(config.plant)
        except AsrcError as exc:
            return reject(str(exc))
        self._values = candidate
        self._config = config.node
        return accept()

    def _reset_paths(self) -> None:
        if not self._mobile:
            return
        p = self._plant.params
        self._odo = WheelOdometry(p.wheel_radius, p.track_width, p.cm_offset)
        self._q_last = (0.0, 0.0)
        self._odo_des = WheelOdometry(p.wheel_radius, p.track_width, p.cm_offset)
        self._qd_last = (0.0, 0.0)                 # the desired robot starts where q = 0
        self._n_des = 0
        self._t_des_path = -math.inf              # stamp of the last desired path pose
        for path in getattr(self, '_paths', ()):
            path.clear()

    def _on_reset(self, request, response):
        """Return the robot back at rest at its start pose; time and payload schedule from 0."""
        self._plant.reset()
        self._reset_paths()
        self._k = 0
        self._cmd = self._zero
        self._done = False
        self._faulted = False
        if self._lockstep and self._started:
            self._publish()                        # the sample of t = 0, awaiting its answer
        response.success = True
        response.message = f'{self._plant.kind} at its start state, t = 0'
        self.get_logger().info(f'reset: {response.message}')
        return response

    # -- stepping -----------------------------------------------------------------------

    def _maybe_start(self) -> None:
        if self._started:
            return
        count = self._js_pub.get_subscription_count()
        if count < self._config.wait_for_subscribers:
            now = time.monotonic()
            self._waiting_said = self._waiting_said or now
            if now - self._waiting_said >= WAITING_SAID:
                self._waiting_said = now
                self.get_logger().info(
                    f'waiting for {self._config.wait_for_subscribers} subscriber(s) on '
                    f'{self._js_pub.topic_name}: {count} so far')
            return
        if self._lockstep and self._cmd_sub.get_publisher_count() < 1:
            return                              # the first command must not be lost
        now = time.monotonic()
        self._gate_since = self._gate_since or now
        missing = unmatched(self, self._recorded)
        # waiting for a controller, the commands must reach the plant from its first step: a
        # simulator started again while the controller ran matched its commands' writer up
        # to 3 s after its states' reader (DDS), and its robot stood still meanwhile
        deaf = self._config.wait_for_subscribers > 0 and self._cmd_sub.get_publisher_count() < 1
        if missing or deaf:                     # a recorder's first samples must not be lost
            if now - self._gate_since < MATCH_WAIT:
                return
            if missing:
                self.get_logger().warn(f'starting although {", ".join(missing)} has not '
                                       f'matched every reader within {MATCH_WAIT:g} s')
            if deaf:
                self.get_logger().warn(f'starting although no {self._cmd_sub.topic_name} '
                                       f'publisher has matched within {MATCH_WAIT:g} s')
        self._started = True
        self._start_timer.cancel()
        self._tick_wall = time.monotonic()
        self._tick_at, self._tick_on_ros = self._timer_now(self._tick_wall)
        if self._config.wait_for_subscribers > 0 and not self._sim_stamps and \
                self._cmd_sub.get_publisher_count() > 0:
            self._hold_since = self._tick_wall  # a controller is there: its first command
        self._publish()

    def _on_command(self, msg: Float64MultiArray) -> None:
        data = tuple(msg.data)
        if len(data) != self._n or not all(math.isfinite(x) for x in data):
            self.get_logger().warn(f'ignoring {self._cmd_sub.topic_name} {list(data)}: need '
                                   f'{self._n} finite numbers', throttle_duration_sec=2.0)
            return
        if self._from_command is not None:
            data = tuple(data[i] for i in self._from_command)     # to the plant's order
        if self._lockstep:
            label = msg.layout.dim[0].label if msg.layout.dim else ''
            if self._awaiting is None or label != self._awaiting:
                return                          # not the answer to the JointState out there
            self._cmd = data
            self._answered = True
            self._advance(self._cmd)
        else:
            self._cmd = data
            self._cmd_wall = time.monotonic()
            self._cmd_label = msg.layout.dim[0].label if msg.layout.dim else ''

    def _timer_now(self, wall: float) -> tuple[float, bool]:
        """Return now on the step timer's clock [s], and whether that is ROS time.

        ROS time once a /clock drives the timer (a player's, at any rate, under the node's
        ``use_sim_time``); ``wall`` (monotonic) otherwise, which system time jumps do not move.
        """
        clock = self._step_clock
        if clock.ros_time_is_active:
            return clock.now().nanoseconds * 1e-9, True
        return wall, False

    def _tick(self) -> None:
        if not self._started or self._done:
            return
        now = time.monotonic()
        at, on_ros = self._timer_now(now)
        # (not across a switch of use_sim_time: the two clocks' seconds do not compare)
        if self._tick_at and on_ros == self._tick_on_ros and \
                at - self._tick_at > 1.5 * self._period:
            # more than half a period late: re-phase (the next tick a period from now, as
            # ros2_control's loop does after an overrun) rather than tick again at once, too
            # soon for the controller, which skips samples under half a period apart
            self.overrun_periods += 1
            self._step_timer.reset()
        self._tick_at, self._tick_on_ros = at, on_ros
        if self._hold_since is not None and self._holding(now):
            return
        # stamped with the wall clock, the plant keeps real time: it steps by the time since
        # its last step (a late or slow timer does not slow the robot down; at most
        # command_timeout at once); with /clock it defines time itself, one period a tick
        dt = self._period if self._sim_stamps else \
            min(max(now - self._tick_wall, 1e-6), self._config.command_timeout)
        self._tick_wall = now
        if time.monotonic() - self._cmd_wall > self._config.command_timeout:
            if self._cmd_wall > -math.inf and not self._silent:
                self._silent = True              # said once per silence
                self.get_logger().warn(
                    f'no command on {self._cmd_sub.topic_name} for '
                    f'{self._config.command_timeout:g} s: zero torque until one comes')
            cmd = self._zero
        else:
            if self._silent:
                self._silent = False
                self.get_logger().info(f'commands back on {self._cmd_sub.topic_name}')
            cmd = self._cmd
        if self._cmd_wall > -math.inf:       # the controller is there: was it in time?
            if self._cmd_label == self._js_label:
                self.answered_periods += 1
            else:
                self.late_periods += 1
        self._advance(cmd, dt)

    def _holding(self, now: float) -> bool:
        """Whether the first sample is still held: no command yet (at most MATCH_WAIT)."""
        waited = now - self._hold_since
        if self._cmd_wall == -math.inf and waited < MATCH_WAIT:
            self._send_js(self._js)               # the first sample again, unchanged
            self.resent += 1
            self._tick_wall = now
            if waited > 1.0:
                self.get_logger().warn(f'waiting for the first command on '
                                       f'{self._cmd_sub.topic_name} (its writer has not '
                                       'matched this reader yet)',
                                       throttle_duration_sec=5.0)
            return True
        if self._cmd_wall == -math.inf:
            self.get_logger().warn(f'stepping although no command has arrived within '
                                   f'{MATCH_WAIT:g} s')
        elif waited > 2.5 * self._period:
            self.get_logger().info(f'the first command arrived {waited:.2f} s after the first '
                                   'sample: stepping from now')
        self._hold_since = None
        return False

    def _publish_diagnostics(self) -> None:
        """Publish the loop's timeliness on /diagnostics (rqt_robot_monitor, bench_ros.py).

        Free-running: ``answered_periods`` stepped with the command answering the JointState
        before, ``late_periods`` with an older one, ``overrun_periods`` a tick more than half a
        period after the one before (the loop itself late, whoever answers it); lockstep:
        ``missed_commands``.
        """
        total = self.answered_periods + self.late_periods
        late = self.late_periods / total if total else 0.0
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK if late < 0.001 else DiagnosticStatus.WARN,
            name=f'{self.get_name()}: loop', hardware_id='',
            message=f'{100 * late:.3f} % of periods without the answer to the last sample')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (
            ('periods', self._k), ('answered_periods', self.answered_periods),
            ('late_periods', self.late_periods), ('overrun_periods', self.overrun_periods),
            ('missed_commands', self.missed_commands),
            ('resent', self.resent))]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def _lockstep_watchdog(self) -> None:
        if self._awaiting is None or self._done:
            return
        now = time.monotonic()
        if not self._answered or now - self._published_wall <= self._config.lockstep_timeout:
            if now - self._sent_wall > LOCKSTEP_RESEND:
                self._send_js(self._js)             # the same sample, in case it was dropped
                self._sent_wall = now
                self.resent += 1
                if not self._answered and now - self._published_wall > 2.0:
                    self.get_logger().warn('lockstep: waiting for the first command on '
                                           f'{self._cmd_sub.topic_name}',
                                           throttle_duration_sec=5.0)
            return
        self.missed_commands += 1
        at = self._awaiting.partition(' ')[2]
        self.get_logger().warn(f'lockstep: no command for t = {at} s '
                               f'within {self._config.lockstep_timeout:g} s: zero torque',
                               throttle_duration_sec=2.0)
        self._advance(self._zero)

    def _advance(self, cmd, dt: float | None = None) -> None:
        self._awaiting = None
        plant = self._plant
        try:
            plant.step(cmd, self._period if dt is None else dt)
            self._faulted = False
        except PlantFault as exc:
            if not self._faulted:                  # once per episode
                self.get_logger().error(f'plant fault {plant.faults}: {exc}')
            self._faulted = True
        if plant.saturated:
            self.get_logger().warn(f'torque {list(cmd)} beyond the motors\' limit '
                                   f'{plant.params.torque_limit_nm} N m: saturated',
                                   throttle_duration_sec=2.0)
        self._k += 1
        if self._n_max is not None and (self._k >= self._n_max if self._sim_stamps else
                                        plant.t >= self._n_max * self._period - 1e-9):
            self._done = True
            self.get_logger().info(f'duration reached: {self._k} periods simulated')
            self.exit_code = 0
            return
        self._publish()

    # -- output -------------------------------------------------------------------------

    def _publish(self) -> None:
        plant = self._plant
        t_sim = self._k * self._period
        if self._sim_stamps:
            stamp = self._js.header.stamp
            sec_to_stamp(t_sim, stamp)
            if self._clock_pub is not None:
                clock = Clock()
                sec_to_stamp(t_sim, clock.clock)
                self._clock_pub.publish(clock)
        else:
            stamp = self.get_clock().now().to_msg()
        q, w = plant.measure()
        js = self._js
        js.header.stamp = stamp
        slots = self._js_slots
        if slots is None:
            js.position, js.velocity, js.effort = list(q), list(w), list(plant.tau_applied)
        else:
            tau = plant.tau_applied
            js.position = [0.0 if i is None else q[i] for i in slots]
            js.velocity = [0.0 if i is None else w[i] for i in slots]
            js.effort = [0.0 if i is None else tau[i] for i in slots]
        if self._lockstep:
            self._awaiting = stamp_label(stamp, self._word)
            self._published_wall = self._sent_wall = time.monotonic()
        else:
            self._js_label = stamp_label(stamp, self._word)
        self._send_js(js)
        pose_odo = self._odo_step(q) if self._mobile else None     # every period, in order
        if self._k % self._monitor_every:
            return                               # monitoring decimated (monitor_rate_hz)
        pm = self._payload_msg
        pm.header.stamp = stamp
        on, mass, where = plant.payload()
        pm.position = [float(on), mass, where]
        self._payload_pub.publish(pm)
        if self._mobile:
            self._publish_base(stamp, w, pose_odo)

    def _odo_step(self, q):
        """Advance the wheel odometry to the encoder angles ``q`` (every period)."""
        pose = self._odo.update(q[0] - self._q_last[0], q[1] - self._q_last[1])
        self._q_last = q
        return pose

    def _publish_base(self, stamp, w, pose_odo) -> None:
        """Publish the mobile base's odometry, ground truth and paths."""
        plant = self._plant
        r, b = plant.params.wheel_radius, plant.params.track_width
        for msg, pose, (wr, wl), pub in ((self._odom_msg, pose_odo, w, self._odom_pub),
                                         (self._truth_msg, plant.pose, plant.w,
                                          self._truth_pub)):
            msg.header.stamp = stamp
            msg.pose.pose.position.x, msg.pose.pose.position.y = pose.x, pose.y
            _yaw_quaternion(msg.pose.pose.orientation, pose.phi)
            msg.twist.twist.linear.x = 0.5 * r * (wr + wl)
            msg.twist.twist.angular.z = r * (wr - wl) / b
            pub.publish(msg)
        if self._path_length and self._k % self._path_every == 0:
            for path, msg in zip(self._paths, (self._odom_msg, self._truth_msg)):
                path.append(msg.header, msg.pose.pose)
        # Paths go out once a second, from this callback after the JointState (a separate
        # timer could land on a due period); serialized, a 600-pose Path takes 0.04 ms.
        if self._path_length and self._k % self._path_publish_every == 0:
            for path, pub in zip(self._paths, self._path_pubs):
                if len(path):
                    pub.publish(path.serialized())      # stamped with its last pose's stamp

    def _on_desired(self, msg: JointState) -> None:
        if len(msg.position) != 2 or not all(math.isfinite(x) for x in msg.position):
            return
        qd = (msg.position[0], msg.position[1])
        pose = self._odo_des.update(qd[0] - self._qd_last[0], qd[1] - self._qd_last[1])
        self._qd_last = qd
        self._n_des += 1
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self._path_length and t >= self._t_des_path + 0.1 - 1e-6:    # a pose per 0.1 s
            self._t_des_path = t
            p = PoseMsg()
            p.position.x, p.position.y = pose.x, pose.y
            _yaw_quaternion(p.orientation, pose.phi)
            self._paths[2].append(msg.header, p)


def main(args=None) -> int:
    """Entry point of ``asrc_simulator`` (``ros2 run asrc_ros asrc_simulator``)."""
    return spin_node('asrc_simulator', AsrcSimulator, args)


if __name__ == '__main__':
    sys.exit(main())
