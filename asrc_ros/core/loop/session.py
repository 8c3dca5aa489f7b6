"""
One control session: what ``asrc_controller`` does with each JointState, without ROS.

The node (``asrc_ros.nodes.controller``), the offline what-if replay (``asrc_whatif``) and the
headless loop (``asrc_run``) all drive a :class:`ControlSession`, so they read, refuse, repeat,
skip and re-anchor the same samples for the same reasons. The node adds only publishers,
subscriptions, timers, services and parameters around it (and the wall-clock watchdog, which
needs a clock).

Life cycle
----------
A sample is ``(stamp, q, q_dot)`` read from a JointState by joint name. Stamps are compared in
integer nanoseconds with ``T = 1 / rate_hz`` and ``gap = sensor_timeout``:

first sample
    Anchors the session: trajectory time 0, and a wheel trajectory (``relative``) starts from
    the wheels' reading, ``q^d(0) = q(first) + trajectory.offset``. For the paper's robot,
    starting at 0, that is the paper's trajectory exactly. The law steps with the nominal ``T``.
next sample, ``T/2 <= stamp - last <= gap``
    Normal: the trajectory time advances by the stamp interval, and so does the law (``dt`` is
    the interval, exactly ``T`` when the stamps are ``T`` apart).
``0 < stamp - last < T/2`` (faster than ``rate_hz``)
    Skipped: not answered, the law untouched (``skipped_samples``); the law steps at most once
    per half period and always over the true elapsed time.
``stamp - last > gap`` (a pause, a stalled source, a far-future stamp), ``stamp - last < -gap``
(a restarted or replayed source), ``enable`` after a disable, or joint angles that jump by more
than their rates explain plus ``max_joint_jump`` (an encoder reset, a swapped source)
    Re-anchored (``reanchors``): the loop was open, so the trajectory resumes where it paused
    (time ``t_last + T``), shifted so that the position error is zero, and the difference of
    the wheel rates from the trajectory's is blended out smoothly over ``reanchor_time`` (a
    quintic ramp of the reference rate: no step in the reference, its acceleration bounded).
    The adaptive gains are kept (bumpless): they describe the plant, not the interrupted run.
``-gap <= stamp - last <= 0``
    Refused as out of order (``rejected_samples``); a sample equal to the one last answered
    (same stamp and positions, as lockstep resends it) is answered again with the same command
    and does not advance the law.
``reset``
    The adaptive state back to its initial values (``theta_hat(t0)``, ``gamma(t0)``, ``K(t0)``,
    the PID integral); the trajectory carries on.
``enable false``
    Zero torque, the law untouched, until ``enable true``; the next sample re-anchors.

The node's watchdog zeroes the torque after ``sensor_timeout`` of wall time without a valid
sample; whether the loop was really open is then decided by the stamps: in lockstep the plant
waited, the stamps are contiguous, and the run goes on exactly as if nothing had happened.

Every command is clipped to ``torque_limit`` (``saturated`` counts them); the law's gains are
bounded by its projection (:mod:`asrc_ros.core.laws.base`), so no sequence of samples can drive
them, or the torque, to infinity.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import NamedTuple, Sequence

from ..params.checks import from_values, joint_names, param, validate_fields
from ..params.errors import AsrcError, ParameterError
from ...contract import stamp_label, stamp_ns
from ..params.paper import COMMAND_UNITS_PER_NM, TORQUE_LIMIT_NM
from ..laws.base import DEFAULT_LAW, LAW_PARAMS, LAWS, Law, make_law_from_params
from .monitor import DiagnosticsParams, PreviewParams
from ..params.paper import CM_OFFSET, TRACK_WIDTH, WHEEL_JOINTS, WHEEL_RADIUS
from ..reference.references import (CmdVelParams, JointTrajectoryReference, Reference,
                                    VelocityReference, quintic, wheel_rates)
from ..reference.trajectories import (WHEEL_TRAJECTORIES, TrajectoryParams, check_joints,
                                      make_trajectory)

__all__ = ['SessionParams', 'ControllerConfig', 'Controller', 'ControlSession', 'Outcome',
           'JointSampler', 'Rejected', 'Reference', 'CONTROLLER_SIGNALS', 'SESSION_SIGNALS',
           'base_signals', 'stamp_ns', 'stamp_label', 'quintic']

#: the per-joint signal groups of every sample, each with one column per joint label
JOINT_GROUPS = ('qd', 'qd_dot', 'q', 'q_dot', 'e', 'e_dot', 'e_f')


def base_signals(labels: Sequence[str]) -> tuple[str, ...]:
    """Return the law-independent signals of a sample for joints labelled ``labels``."""
    return ('t', *(f'{g}_{label}' for g in JOINT_GROUPS for label in labels),
            'norm_e', 'norm_e_f', 'norm_xi', *(f'tau_{label}' for label in labels), 'norm_tau')


#: the law-independent signals of the wheeled robot (labels r, l), first in its records
CONTROLLER_SIGNALS: tuple[str, ...] = base_signals(('r', 'l'))

#: the session's signals, after the law's in every record: enabled, the counters, the node's
#: watchdog flag, and whether this sample's command was clipped
SESSION_SIGNALS: tuple[str, ...] = ('enabled', 'rejected_samples', 'stale', 'saturated',
                                    'skipped_samples', 'reanchors')


# ---------------------------------------------------------------------------------------------
# the session's regular sample, once: plain Python on sequences, also compiled into the
# headless loop (asrc_ros.core.loop.fastloop); index loops, so both give the same floats

def _joint_jump(gap_ns, q, q_dot, q_prev, q_dot_prev):
    """Return how far the joints moved beyond what their rates explain over ``gap_ns`` [rad]."""
    h = 0.5e-9 * gap_ns
    moved = 0.0
    for i in range(len(q)):
        m = abs(q[i] - q_prev[i] - h * (q_dot[i] + q_dot_prev[i]))
        if m > moved:
            moved = m
    return moved


def _tracking_errors(q, q_dot, qd, qd_dot, e, e_dot):
    """Write the tracking errors ``e = q - q^d`` and ``e_dot = q_dot - q^d_dot``."""
    for i in range(len(q)):
        e[i] = q[i] - qd[i]
        e_dot[i] = q_dot[i] - qd_dot[i]


def _clip_torque(tau, limits):
    """Clip ``tau`` to ``+-limits`` in place; return whether any entry was beyond its limit."""
    saturated = False
    for i in range(len(tau)):
        if abs(tau[i]) > limits[i]:
            saturated = True
    if saturated:
        for i in range(len(tau)):
            tau[i] = min(max(tau[i], -limits[i]), limits[i])
    return saturated


def _record_base(row, t, qd, qd_dot, q, q_dot, e, e_dot, e_f, norm_e, norm_e_f, norm_xi, tau,
                 norm_tau):
    """Write a sample's :func:`base_signals` into ``row``, in their order, for n joints."""
    n = len(q)
    row[0] = t
    for i in range(n):                  # the groups of JOINT_GROUPS, one column per joint
        row[1 + i] = qd[i]
        row[1 + n + i] = qd_dot[i]
        row[1 + 2 * n + i] = q[i]
        row[1 + 3 * n + i] = q_dot[i]
        row[1 + 4 * n + i] = e[i]
        row[1 + 5 * n + i] = e_dot[i]
        row[1 + 6 * n + i] = e_f[i]
        row[4 + 7 * n + i] = tau[i]
    row[1 + 7 * n] = norm_e
    row[2 + 7 * n] = norm_e_f
    row[3 + 7 * n] = norm_xi
    row[4 + 8 * n] = norm_tau


def _record_session(row, c, enabled, rejected, stale, saturated, skipped, reanchors):
    """Write the :data:`SESSION_SIGNALS` into ``row`` from column ``c`` on, in their order."""
    row[c] = enabled
    row[c + 1] = rejected
    row[c + 2] = stale
    row[c + 3] = saturated
    row[c + 4] = skipped
    row[c + 5] = reanchors


@dataclass(frozen=True)
class SessionParams:
    """The controller's own parameters: which law, its rate, limits and life cycle."""

    controller: str = param(DEFAULT_LAW, 'string', f'Control law: {" | ".join(LAWS)} (its '
                            f'parameters: {", ".join(k + ".*" for k in LAWS)}).',
                            choices=tuple(LAWS), read_only=True)
    reference: str = param('internal', 'string', 'What the controller tracks: internal (the '
                           'trajectory.* below), cmd_vel (a base velocity on ~/cmd_vel, '
                           'cmd_vel.*) or joint_trajectory (joint angles on '
                           '~/joint_trajectory).',
                           choices=('internal', 'cmd_vel', 'joint_trajectory'), read_only=True)
    rate_hz: float = param(50.0, 'double', 'Control rate; the paper samples at 20 ms.',
                           lo=1.0, hi=10000.0, unit='Hz', read_only=True)
    command_units_per_nm: float = param(
        COMMAND_UNITS_PER_NM, 'double', "The paper's torque units per N m: the law (its gains "
        'are the paper\'s) commands in them, the wire carries N m (REP 103).', lo=1e-3,
        hi=1e5)
    torque_limit: tuple[float, ...] = param(
        (TORQUE_LIMIT_NM,), 'double_array', 'Symmetric limit on each joint torque (1 value for '
        'all, or one per joint in joints order); beyond it the command is clipped and '
        'counted.', lo=1e-3,
        hi=1e4, unit='N m')
    wheel_radius: float = param(WHEEL_RADIUS, 'double', 'Wheel radius (cmd_vel to '
                                "wheel rates, the lawn mower's turns; diff_drive_controller's "
                                "name).", lo=0.01, hi=1.0, unit='m', read_only=True)
    wheel_separation: float = param(TRACK_WIDTH, 'double', 'Distance between the '
                                    "wheels (the paper's b).", lo=0.05, hi=5.0, unit='m',
                                    read_only=True)
    cm_offset: float = param(CM_OFFSET, 'double', "The reference point (x_c, y_c) "
                             "ahead of the axle where E_p is measured (the paper's d; the "
                             "plant's cm_offset).", lo=-1.0, hi=1.0, unit='m', read_only=True)
    sensor_timeout: float = param(0.1, 'double', 'No valid JointState for this long -> zero '
                                  'torque; a stamp gap longer than this re-anchors the session '
                                  '(>= one period).', lo=1e-3, hi=5.0, unit='s')
    reanchor_time: float = param(1.0, 'double', 'After a re-anchor, the wheel-rate mismatch is '
                                 'blended out of the reference over this long (0: at once).',
                                 lo=0.0, hi=60.0, unit='s')
    max_joint_jump: float = param(0.5, 'double', 'A joint angle that moves this much more than '
                                  'its rates explain is a restarted source: re-anchor.',
                                  lo=1e-3, hi=1e3, unit='rad')
    joints: tuple[str, ...] = param(WHEEL_JOINTS, 'string_array',
                                    'The controlled joints, read from JointState by name, in '
                                    "the order of the command's entries (an effort "
                                    "controller's joints).", read_only=True)
    right_wheel_names: tuple[str, ...] = param(
        WHEEL_JOINTS[:1], 'string_array', "Differential drive: the right wheel's joint "
        "(diff_drive_controller's name). When joints are the two wheels, in either order, the "
        'sides decide cmd_vel, the wheel trajectories and the signals r, l.', read_only=True)
    left_wheel_names: tuple[str, ...] = param(
        WHEEL_JOINTS[1:], 'string_array', "Differential drive: the left wheel's joint.",
        read_only=True)
    joint_labels: tuple[str, ...] = param(('r', 'l'), 'string_array', 'The suffixes of their '
                                          'signals in ~/state (q_r, tau_l ...): right, left '
                                          'for a differential drive, else in joints order.',
                                          read_only=True)
    monitor_rate_hz: float = param(0.0, 'double', 'Rate of ~/state and desired_joint_states, '
                                   'which the loop does not need; 0: every sample. About 50 '
                                   'for control rates of hundreds of Hz.', lo=0.0, hi=10000.0,
                                   unit='Hz', read_only=True)
    publish_on: str = param('joint_state', 'string', 'joint_state: one command per arriving '
                            'JointState (lowest latency, lockstep); timer: commands from a '
                            'timer at rate_hz on the node clock.',
                            choices=('joint_state', 'timer'), read_only=True)
    autostart: bool = param(True, 'bool', 'The node configures and activates itself at '
                            'start-up (false: it waits, unconfigured, for ros2 lifecycle set).',
                            read_only=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.sensor_timeout < self.period:
            raise ParameterError('sensor_timeout', self.sensor_timeout,
                                 f'must be >= one period, 1 / rate_hz = {self.period:g} s')
        joint_names('joints', self.joints)
        self._check_sides()
        labels = self.joint_labels
        if len(labels) != len(self.joints) or len(set(labels)) != len(labels) or \
                not all(re.fullmatch(r'[A-Za-z0-9_]+', label) for label in labels):
            raise ParameterError('joint_labels', list(labels), f'must be {len(self.joints)} '
                                 'different names of letters, digits and _, one per joint')
        if len(self.torque_limit) not in (1, len(self.joints)):
            raise ParameterError('torque_limit', list(self.torque_limit),
                                 f'must have 1 or {len(self.joints)} entries')

    @property
    def period(self) -> float:
        """The nominal sample period ``1 / rate_hz`` [s]."""
        return 1.0 / self.rate_hz

    def _check_sides(self) -> None:
        """Joints that name a wheel are exactly the two wheels, one per side."""
        right, left = self.right_wheel_names, self.left_wheel_names
        if not set(self.joints) & {*right, *left}:
            return                                  # not a differential drive: any joints
        if len(right) != 1 or len(left) != 1 or right == left:
            raise ParameterError('right_wheel_names', list(right),
                                 f'a differential drive has one wheel per side, different '
                                 f'from left_wheel_names = {list(left)}')
        if sorted(self.joints) != sorted((*right, *left)):
            raise ParameterError('joints', list(self.joints),
                                 f'must be the wheels right_wheel_names {list(right)} and '
                                 f"left_wheel_names {list(left)}, in the command's order (or "
                                 'name no wheel)')

    @property
    def diff_drive(self) -> bool:
        """Whether the joints are a differential drive's two wheels (named by side)."""
        return bool(set(self.joints) & {*self.right_wheel_names, *self.left_wheel_names})

    @property
    def law_joints(self) -> tuple[str, ...]:
        """The joints in the law's order: (right, left) for a differential drive, else joints."""
        if self.diff_drive:
            return (self.right_wheel_names[0], self.left_wheel_names[0])
        return self.joints

    @property
    def command_order(self) -> tuple[int, ...]:
        """For each entry of the command (``joints``), its index in :attr:`law_joints`."""
        return tuple(self.law_joints.index(j) for j in self.joints)

    @property
    def n(self) -> int:
        """Degrees of freedom: the number of joints."""
        return len(self.joints)

    @property
    def limits(self) -> tuple[float, ...]:
        """``torque_limit`` per joint in the law's order (given in ``joints`` order) [N m]."""
        if len(self.torque_limit) == 1:
            return self.torque_limit * self.n
        return tuple(self.torque_limit[self.joints.index(j)] for j in self.law_joints)


def _regressor_size(kind: str, p_cls: type, values: dict) -> dict:
    """Return the parameters a law built with a plant's regressor gets: its size, checked."""
    if not LAWS[kind].NEEDS_REGRESSOR:
        return {}
    from ..plants.base import regressors
    name = values.get(f'{kind}.regressor', p_cls.regressor)
    known = regressors()
    if name not in known:
        raise ParameterError(f'{kind}.regressor', name, f'must be one of {sorted(known)}')
    return {'n_theta': len(known[name].names)}


def _law(config: 'ControllerConfig') -> Law:
    """Return the law in use of ``config``, with its plant's regressor if it takes one."""
    cls = LAWS[config.kind]
    if cls.NEEDS_REGRESSOR:
        from ..plants.base import regressors
        return cls(config.law_params, regressor=regressors()[config.law_params.regressor])
    return make_law_from_params(config.kind, config.law_params)


@dataclass(frozen=True)
class ControllerConfig:
    """
    Every parameter of the controller, validated as a whole.

    Every law's parameters are built and checked, not only the one in use, so a value
    that one law would refuse is refused whichever law runs.
    """

    session: SessionParams
    trajectory: TrajectoryParams
    cmd_vel: CmdVelParams
    laws: dict
    diagnostics: DiagnosticsParams = DiagnosticsParams()
    preview: PreviewParams = PreviewParams()

    @classmethod
    def from_values(cls, values: dict) -> 'ControllerConfig':
        """Build from the controller's ``name -> value`` parameters.

        Names as ``rate_hz``, ``asrc.varpi``, ``trajectory.kind`` ...; raises ParameterError.
        """
        session = from_values(SessionParams, values)
        trajectory = TrajectoryParams.from_values(values)
        n = session.n
        # an anti-windup (PID's) acts at the limit in the law's units (the smallest joint's)
        limit = min(session.limits) * session.command_units_per_nm
        laws = {kind: from_values(p_cls, values, kind, n=n,
                                  **({'torque_limit': limit}
                                     if LAWS[kind].NEEDS_TORQUE_LIMIT else {}),
                                  **_regressor_size(kind, p_cls, values))
                for kind, p_cls in LAW_PARAMS.items()}
        config = cls(session, trajectory, CmdVelParams.from_values(values), laws,
                     DiagnosticsParams.from_values(values), PreviewParams.from_values(values))
        Controller._trajectory(config)                    # the one in use fits the joints
        check_joints(trajectory, n)                       # and so would every other
        return config

    @property
    def kind(self) -> str:
        """The law in use (a key of :data:`~asrc_ros.core.laws.base.LAWS`)."""
        return self.session.controller

    @property
    def law_params(self):
        """The parameters of the law in use."""
        return self.laws[self.kind]


# --------------------------------------------------------------------------- the controller

class Controller:
    """
    The law, the reference and the torque limit of one controller, as the session holds them.

    ``compute(t, q, q_dot, dt)`` is one sample: errors from the measured joint state and the
    reference at ``t``, the law's command (the paper's units) clipped to ``torque_limit``
    (``saturated``), the law advancing by ``dt``; it returns the joint torques in N m, the
    command divided by ``command_units_per_nm``. ``record()`` then gives that sample's signals,
    named by :attr:`signal_names`: :func:`base_signals` of the joint labels (the paper's units)
    and the law's own (its adaptive gains as the input used them, before the update).
    """

    def __init__(self, config: ControllerConfig | dict) -> None:
        if not isinstance(config, ControllerConfig):
            config = ControllerConfig.from_values(config)
        self.config = config
        self.period = config.session.period
        self._scale(config)
        self.law: Law = _law(config)
        self.reference = Reference(self._trajectory(config))
        self.saturated = False
        base = base_signals(config.session.joint_labels)
        self._n_base = len(base)
        self.signal_names = base + self.law.signal_names()
        self._record = [math.nan] * len(self.signal_names)

    def update(self, config: ControllerConfig) -> None:
        """Take ``config`` from the next sample on, keeping the adaptive state.

        A new trajectory starts unanchored: the session anchors it at the next sample.
        """
        if config.kind != self.config.kind:
            raise ParameterError('controller', config.kind, 'cannot change while running')
        self.law.set_params(config.law_params)
        if config.trajectory != self.config.trajectory:      # the session re-anchors it
            self.reference = Reference(self._trajectory(config))
        if isinstance(self.reference.trajectory, VelocityReference):
            self.reference.trajectory.max_acceleration = config.cmd_vel.max_wheel_acceleration
        self._scale(config)
        self.config = config

    def _scale(self, config: ControllerConfig) -> None:
        s = config.session
        self.units_per_nm = s.command_units_per_nm
        self.limits = [x * s.command_units_per_nm for x in s.limits]   # in the law's units

    @staticmethod
    def _trajectory(config: ControllerConfig):
        s, p = config.session, config.trajectory
        wheels = s.reference == 'cmd_vel' or (s.reference == 'internal' and
                                              p.kind in WHEEL_TRAJECTORIES)
        if wheels and not s.diff_drive:
            what = 'cmd_vel' if s.reference == 'cmd_vel' else f'trajectory.kind {p.kind}'
            raise ParameterError('joints', list(s.joints),
                                 f'{what} drives the wheels by side: joints must be '
                                 f'right_wheel_names {list(s.right_wheel_names)} and '
                                 f'left_wheel_names {list(s.left_wheel_names)}')
        if s.reference == 'cmd_vel':
            return VelocityReference(config.cmd_vel.max_wheel_acceleration)
        if s.reference == 'joint_trajectory':
            return JointTrajectoryReference(s.n)
        return make_trajectory(p, n=s.n, wheel_radius=s.wheel_radius,
                               track_width=s.wheel_separation)

    def compute(self, t: float, q, q_dot, dt: float | None = None) -> list[float]:
        """One sample at trajectory time ``t``; the law advances by ``dt`` (default: T)."""
        qd, qd_dot, qd_ddot = self.reference.sample(t)
        e, e_dot = [0.0] * len(q), [0.0] * len(q)
        _tracking_errors(q, q_dot, qd, qd_dot, e, e_dot)
        law = self.law
        if law.NEEDS_STATE:                 # a regressor of the dynamics: q, q_dot, q^d_ddot
            tau = law.step(e, e_dot, self.period if dt is None else dt, q=q, q_dot=q_dot,
                           qd_ddot=qd_ddot)
        else:
            tau = law.step(e, e_dot, self.period if dt is None else dt)
        tau = list(tau)
        self.saturated = _clip_torque(tau, self.limits)
        st, e_f = law.state, law.e_f                                      # eq. (r)
        row = [0.0] * self._n_base
        _record_base(row, t, qd, qd_dot, q, q_dot, e, e_dot, e_f, st.norm_e, math.hypot(*e_f),
                     st.norm_xi, tau, math.hypot(*tau))
        self._record = row + law.signals()
        k = self.units_per_nm
        return [x / k for x in tau]                                       # N m on the wire

    def record(self) -> list[float]:
        """Return the signals of the last sample, in the order of :attr:`signal_names`."""
        return self._record


# --------------------------------------------------------------------------- samples

class Rejected(AsrcError):
    """A sample the controller refuses; the message says why."""


#: the largest joint angle [rad] and rate [rad/s] a sample may carry: beyond any physical
#: joint (a wheel at 12 rad/s reaches 1e9 rad after 2.6 years); larger values are refused
MAX_ANGLE = 1e9
MAX_RATE = 1e5


class JointSampler:
    """
    The controlled joints of a JointState, read by exact name.

    ``parse(msg)`` returns ``(stamp_ns, q, q_dot)`` (``q_dot`` None when the message has no
    velocities) or raises :class:`Rejected`: a duplicated name, a missing joint (names must
    match exactly: ``'right_wheel_joint'`` with a NUL appended is not ``'right_wheel_joint'``),
    lengths that do not match the names, values that are not finite or beyond :data:`MAX_ANGLE` /
    :data:`MAX_RATE`, a stamp's ``nanosec`` not below 1e9. A message is anything with
    ``name``, ``position``, ``velocity`` and ``header.stamp.sec`` / ``.nanosec`` (rosbags'
    and rclpy's sensor_msgs/JointState).
    """

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)

    def indices(self, msg) -> list[int]:
        """Where each controlled joint is in ``msg``; Rejected if missing or ambiguous."""
        names = list(msg.name)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise Rejected(f'duplicated joint names {dup} in {names}')
        try:
            return [names.index(j) for j in self.joints]
        except ValueError:
            raise Rejected(f'missing joint: need {list(self.joints)}, got {names}') from None

    def parse(self, msg) -> tuple[int, tuple[float, ...], tuple[float, ...] | None]:
        """``(stamp_ns, q, q_dot or None)`` of ``msg``; raises :class:`Rejected`."""
        idx = self.indices(msg)
        n = len(msg.name)
        if len(msg.position) != n:
            raise Rejected(f'{len(msg.position)} positions for {n} names')
        q = tuple(float(msg.position[i]) for i in idx)
        if not all(map(math.isfinite, q)):
            raise Rejected(f'position not finite: {list(q)}')
        if max(map(abs, q)) > MAX_ANGLE:
            raise Rejected(f'position {list(q)}: beyond any joint, |q| <= {MAX_ANGLE:g} rad')
        stamp = msg.header.stamp
        if not 0 <= stamp.nanosec < 1_000_000_000:
            raise Rejected(f'stamp nanosec = {stamp.nanosec}: must be in [0, 1e9)')
        if len(msg.velocity) == n:
            q_dot = tuple(float(msg.velocity[i]) for i in idx)
            if not all(map(math.isfinite, q_dot)):
                raise Rejected(f'velocity not finite: {list(q_dot)}')
            if max(map(abs, q_dot)) > MAX_RATE:
                raise Rejected(f'velocity {list(q_dot)}: beyond any joint, |q_dot| <= '
                               f'{MAX_RATE:g} rad/s')
        elif len(msg.velocity) == 0:
            q_dot = None
        else:
            raise Rejected(f'{len(msg.velocity)} velocities for {n} names')
        return stamp_ns(stamp), q, q_dot


# --------------------------------------------------------------------------- the session

class Outcome(NamedTuple):
    """What the controller does with one sample."""

    #: command (the law stepped), repeat (the last answer again), disabled (zero torque),
    #: skipped (faster than rate_hz: no answer), rejected (no answer; ``reason`` says why)
    kind: str
    tau: tuple[float, ...] | None = None
    reason: str = ''


class _Used(NamedTuple):
    stamp_ns: int
    t: float
    q: tuple[float, ...]
    q_dot: tuple[float, ...]


class ControlSession:
    """
    The controller's handling of samples over its whole life (see the module docstring).

    Parameters
    ----------
    config : ControllerConfig or dict
        The controller's parameters (a flat mapping is validated first).

    """

    def __init__(self, config: ControllerConfig | dict) -> None:
        self.controller = Controller(config)
        s = self.config.session
        self.sampler = JointSampler(s.law_joints)
        # the command's entries (joints order) from the law's (right, left or joints order)
        order = s.command_order
        self._to_command = None if order == tuple(range(s.n)) else order
        self.period = s.period
        self.period_ns = int(round(1e9 / s.rate_hz))
        self.enabled = True
        self.rejected = 0
        self.skipped = 0
        self.reanchors = 0
        self.saturated = 0
        self.repeats = 0
        self.reason = ''                        # why the last sample was refused or re-anchored
        self._used: _Used | None = None         # the last sample the law stepped on
        self._seen: tuple[int, tuple[float, ...]] | None = None   # the last parsed sample
        self._reanchor = ''                     # why the next sample re-anchors ('': it won't)
        self._answer: tuple[str, tuple[float, ...], tuple[float, ...]] | None = None
        self._pending = None

    # -- configuration --------------------------------------------------------------------

    @property
    def config(self) -> ControllerConfig:
        """The parameters in force (a pending update shows from the next sample on)."""
        return self.controller.config

    @property
    def law(self) -> Law:
        """The control law."""
        return self.controller.law

    def check_update(self, config: ControllerConfig) -> None:
        """Raise ParameterError if ``config`` cannot replace the running one."""
        old = self.config
        if config.kind != old.kind:
            raise ParameterError('controller', config.kind, 'cannot change while running')
        if config.session.rate_hz != old.session.rate_hz or \
                config.session.joints != old.session.joints or \
                config.session.publish_on != old.session.publish_on:
            raise ParameterError('rate_hz', config.session.rate_hz,
                                 'rate_hz, the joint names and publish_on cannot change '
                                 'while running')
        for name in self.law.FIXED:
            if getattr(config.law_params, name) != getattr(old.law_params, name):
                raise ParameterError(name, getattr(config.law_params, name),
                                     'cannot change while running')

    def update(self, config: ControllerConfig) -> None:
        """Take ``config`` from the next sample on (checked first: ParameterError)."""
        self.check_update(config)
        self._pending = config

    def reset(self) -> None:
        """Reset the adaptive state to its initial values; the trajectory carries on."""
        self.law.reset()

    def set_enabled(self, enabled: bool) -> None:
        """Disable (zero torque, law untouched) or enable (the next sample re-anchors)."""
        if enabled and not self.enabled:
            self._reanchor = 'enabled again'
        self.enabled = bool(enabled)

    # -- commanded references ---------------------------------------------------------

    def command_velocity(self, v: float, omega: float) -> None:
        """Set the base velocity [m/s, rad/s] to reach (``reference: cmd_vel``).

        (0, 0): come to rest.
        """
        ref = self.controller.reference.trajectory
        if not isinstance(ref, VelocityReference):
            raise Rejected('a velocity command, but the reference is not cmd_vel')
        s = self.config.session
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise Rejected(f'velocity ({v}, {omega}) not finite')
        ref.set_target(wheel_rates(v, omega, s.wheel_radius, s.wheel_separation))

    def command_trajectory(self, names: Sequence[str], times: Sequence[float],
                           positions: Sequence[Sequence[float]],
                           velocities: Sequence[Sequence[float]] = (),
                           delay: float = 0.0) -> None:
        """Track points for the named joints (``reference: joint_trajectory``).

        The points are ``times`` after the last sample plus ``delay``; raises Rejected.
        """
        ref = self.controller.reference.trajectory
        if not isinstance(ref, JointTrajectoryReference):
            raise Rejected('a joint trajectory, but the reference is not joint_trajectory')
        names = list(names)
        try:
            idx = [names.index(j) for j in self.sampler.joints]
        except ValueError:
            raise Rejected(f'joint trajectory for {names}: need {list(self.sampler.joints)}') \
                from None
        if len(set(names)) != len(names):
            raise Rejected(f'duplicated joint names {names}')
        pick = [[float(p[i]) for i in idx] for p in positions]
        vel = [[float(v[i]) for i in idx] if len(v) == len(names) else [] for v in velocities] \
            if velocities else None
        t_now = (self._used.t if self._used is not None else 0.0) + max(0.0, delay)
        try:
            ref.follow(t_now, list(times), pick, vel)
        except ParameterError as exc:
            raise Rejected(str(exc)) from None

    # -- samples --------------------------------------------------------------------------

    def is_repeat(self, msg) -> bool:
        """``msg`` is the sample last answered, sent again (same stamp label and positions)."""
        if self._answer is None or self._answer[0] != stamp_label(msg.header.stamp):
            return False
        try:
            idx = self.sampler.indices(msg)
            return tuple(float(msg.position[i]) for i in idx) == self._answer[2]
        except (Rejected, IndexError):
            return False

    def on_message(self, msg) -> Outcome:
        """One JointState: a repeat, or parsed and stepped (:meth:`on_sample`)."""
        if self.is_repeat(msg):
            self.repeats += 1
            return Outcome('repeat', self._answer[1])
        try:
            stamp, q, q_dot = self.sampler.parse(msg)
        except Rejected as exc:
            return self._refuse(str(exc))
        out = self.on_sample(stamp, q, q_dot)
        if out.kind == 'command':
            self._answer = (stamp_label(msg.header.stamp), out.tau, q)
        return out

    def parse(self, msg):
        """Parse ``msg`` for a later :meth:`on_sample` (timer mode); None if refused."""
        try:
            return self.sampler.parse(msg)
        except Rejected as exc:
            self._refuse(str(exc))
            return None

    def apply_pending(self) -> None:
        """Take a pending :meth:`update` now, as the next sample does first."""
        if self._pending is not None:
            if self._pending.trajectory != self.config.trajectory:
                self._reanchor = 'trajectory changed'
            self.controller.update(self._pending)
            self._pending = None

    def on_sample(self, stamp: int, q: Sequence[float],
                  q_dot: Sequence[float] | None) -> Outcome:
        """One sample stamped ``stamp`` [ns]: classified, then stepped, skipped or refused."""
        self.apply_pending()
        q = tuple(q)
        seen, self._seen = self._seen, (stamp, q)
        if q_dot is None:                       # difference from the last sample parsed
            gap = seen and stamp - seen[0]
            if not seen or not 0 < gap <= self._gap_ns:
                return self._refuse('no velocity and no recent earlier sample to difference')
            q_dot = tuple((a - b) * 1e9 / gap for a, b in zip(q, seen[1]))
        q_dot = tuple(q_dot)
        if not self.enabled:
            self._reanchor = 'enabled again'
            return Outcome('disabled', (0.0,) * len(q))
        used = self._used
        dt = self.period
        if used is None:
            t = 0.0
            ref = self.controller.reference
            if hasattr(ref.trajectory, 'start_at'):
                ref.trajectory.start_at(q)          # an absolute reference holds the wheels
            ref.anchor(0.0, q if ref.relative else ())
        else:
            gap = stamp - used.stamp_ns
            why = self._why_reanchor(gap, used, q, q_dot)
            if why:
                t = used.t + self.period
                self._anchor(t, q, q_dot, why)
            elif gap <= 0:
                return self._refuse(f'stamp {stamp * 1e-9:.9f} s is not after the last one, '
                                    f'{used.stamp_ns * 1e-9:.9f} s')
            elif gap < self.period_ns // 2:
                self.skipped += 1
                return Outcome('skipped')
            else:
                t = used.t + (stamp - used.stamp_ns) / 1e9
                dt = self.period if gap == self.period_ns else gap / 1e9
        self._reanchor = ''
        self._used = _Used(stamp, t, q, q_dot)
        try:
            tau = self.controller.compute(t, q, q_dot, dt)
        except AsrcError as exc:                # the law refuses (never with a valid sample)
            return self._refuse(f'sample refused by the law: {exc}')
        if not all(map(math.isfinite, tau)):
            return self._refuse(f'non-finite torque {tau}: zero instead')
        if self.controller.saturated:
            self.saturated += 1
        if self._to_command is not None:
            tau = [tau[i] for i in self._to_command]
        return Outcome('command', tuple(tau))

    @property
    def _gap_ns(self) -> int:
        return int(round(self.config.session.sensor_timeout * 1e9))

    def _why_reanchor(self, gap: int, used: _Used, q, q_dot) -> str:
        """Why the sample after ``used`` must re-anchor the session ('' if it must not)."""
        if self._reanchor:
            return self._reanchor
        limit = self._gap_ns
        if gap > limit:
            return f'stamp {gap * 1e-9:.3f} s after the last one (> sensor_timeout)'
        if gap < -limit:
            return f'stamp {-gap * 1e-9:.3f} s before the last one: a restarted source'
        if gap > 0:
            moved = _joint_jump(gap, q, q_dot, used.q, used.q_dot)
            if moved > self.config.session.max_joint_jump:
                return f'joints moved {moved:.3g} rad more than their rates explain'
        return ''

    def _anchor(self, t: float, q, q_dot, why: str) -> None:
        """Re-anchor the reference at ``t`` on the sample ``(q, q_dot)``."""
        ref = self.controller.reference
        qd, qd_dot, _ = ref.trajectory.sample(t)
        shift = tuple(a - b for a, b in zip(q, qd))
        dv = tuple(a - b for a, b in zip(q_dot, qd_dot))
        ref.anchor(t, shift, dv, self.config.session.reanchor_time)
        self.reanchors += 1
        self.reason = why

    def _refuse(self, reason: str) -> Outcome:
        self.rejected += 1
        self.reason = reason
        return Outcome('rejected', reason=reason)

    # -- signals --------------------------------------------------------------------------

    @property
    def signal_names(self) -> tuple[str, ...]:
        """The names of :meth:`record`: the controller's, then :data:`SESSION_SIGNALS`."""
        return self.controller.signal_names + SESSION_SIGNALS

    def record(self, stale: bool = False) -> list[float]:
        """Return the last sample's signals, named by :attr:`signal_names`."""
        row = [0.0] * len(SESSION_SIGNALS)
        _record_session(row, 0, float(self.enabled), float(self.rejected), float(stale),
                        float(self.controller.saturated), float(self.skipped),
                        float(self.reanchors))
        return self.controller.record() + row
