"""
What the controller tracks: a trajectory, re-anchored by the session, or commands from outside.

:class:`Reference` wraps a trajectory (:mod:`asrc_ros.core.reference.trajectories`) with the
session's anchor. A wheel-angle trajectory (``relative``) is shifted for good (its angles count
from wherever the encoders started); an absolute one is blended back onto itself. Either way the
mismatch of the rates at a re-anchor fades out over ``blend`` seconds on quintic polynomials, so
the reference has no step and a bounded acceleration.

The command references turn messages into a trajectory the same loop tracks:

- :class:`VelocityReference` (``reference: cmd_vel``): a base velocity ``(v, omega)`` through
  eq. (S) to wheel rates, ``theta_dot_r = (v + omega b / 2) / r_w``, ``theta_dot_l = (v -
  omega b / 2) / r_w``; the reference rates follow the target within ``max_wheel_acceleration``
  and the angles integrate them. A target of zero (a stale command) brings it to rest.
- :class:`JointTrajectoryReference` (``reference: joint_trajectory``): wheel angles and rates at
  times (trajectory_msgs/JointTrajectory), interpolated by cubic Hermite segments from where the
  reference is when the trajectory arrives; after the last point it holds still.

``sample(t)`` returns ``(q, q_dot, q_ddot)`` at trajectory time ``t`` (non-decreasing, as the
session samples it).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

from ..params.checks import from_values, param, validate_fields
from ..params.errors import ParameterError

__all__ = ['Reference', 'VelocityReference', 'JointTrajectoryReference', 'quintic',
           'wheel_rates', 'CmdVelParams']


@dataclass(frozen=True)
class CmdVelParams:
    """``reference: cmd_vel``: how the base velocity commands are read (``cmd_vel.*``)."""

    timeout: float = param(0.5, 'double', 'A command older than this brings the reference to '
                           "rest (diff_drive_controller's cmd_vel_timeout).", lo=0.01, hi=10.0,
                           unit='s')
    stamped: bool = param(True, 'bool', 'geometry_msgs/TwistStamped (Jazzy) or, false, plain '
                          'Twist (teleop tools).', read_only=True)
    max_wheel_acceleration: float = param(10.0, 'double', 'The reference wheel rates change at '
                                          "most this fast (the P3-DX's 1 m/s^2 / 0.0975 m).",
                                          lo=0.1, hi=1000.0, unit='rad/s^2')

    def __post_init__(self) -> None:
        validate_fields(self)

    @classmethod
    def from_values(cls, values: dict) -> 'CmdVelParams':
        """From a node's parameters (``cmd_vel.timeout`` ...), ignoring the others."""
        return from_values(cls, values, 'cmd_vel')


def quintic(u: float) -> tuple[float, float, float]:
    """``S(u) = 10u^3 - 15u^4 + 6u^5`` on [0, 1], its derivative and ``int_0^u (1 - S)``."""
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    ds = 30.0 * u2 * (1.0 - u) * (1.0 - u)
    integral = u - u2 * u2 * (2.5 - 3.0 * u + u2)
    return s, ds, integral


def _hermite_v(u: float) -> tuple[float, float, float]:
    """``h(u) = u - 6u^3 + 8u^4 - 3u^5``.

    h(0) = 0, h'(0) = 1, zero with h' and h'' at 1 and h''(0) = 0; and its two derivatives.
    """
    u2 = u * u
    h = u - u2 * u * (6.0 - 8.0 * u + 3.0 * u2)
    dh = 1.0 - u2 * (18.0 - 32.0 * u + 15.0 * u2)
    ddh = -u * (36.0 - 96.0 * u + 60.0 * u2)
    return h, dh, ddh


class Reference:
    """
    The trajectory as the controller tracks it: shifted or blended by the session's anchor.

    ``anchor(t, dq, dv, blend)``: from ``t`` on, a relative trajectory is shifted by ``dq`` and
    its rates differ by ``dv``, fading out over ``blend`` seconds (``q_dot_ref = q_dot^d +
    dv (1 - S(u))``, ``u = (t - t_anchor) / blend``, the position its integral); an absolute
    one differs by ``dq`` and ``dv`` at ``t``, both fading out on quintic Hermite polynomials.
    """

    def __init__(self, trajectory) -> None:
        self.trajectory = trajectory
        self.relative = bool(getattr(trajectory, 'relative', True))
        self.shift: tuple[float, ...] = ()
        self.dq: tuple[float, ...] = ()
        self.dv: tuple[float, ...] = ()
        self.t_anchor = 0.0
        self.blend = 0.0

    def anchor(self, t: float, dq: Sequence[float], dv: Sequence[float] = (),
               blend: float = 0.0) -> None:
        """Return the reference at ``t``: the trajectory's plus ``dq``, its rate plus ``dv``."""
        self.t_anchor = t
        self.blend = blend
        self.dv = tuple(dv) if blend > 0.0 and any(dv) else ()
        if self.relative:
            self.shift = tuple(dq) if any(dq) else ()        # () : the trajectory as it is
            self.dq = ()
        else:
            self.shift = ()
            self.dq = tuple(dq) if blend > 0.0 and any(dq) else ()

    def sample(self, t: float):
        """``(q_ref, q_dot_ref, q_ddot_ref)`` at trajectory time ``t``."""
        if not self.shift and not self.dv and not self.dq:
            return self.trajectory.sample(t)
        qd, qd_dot, qd_ddot = self.trajectory.sample(t)
        if self.shift:
            qd = tuple(a + b for a, b in zip(qd, self.shift))
        if not (self.dv or self.dq):
            return qd, qd_dot, qd_ddot
        T = self.blend
        u = (t - self.t_anchor) / T
        if u >= 1.0:                          # done: a relative one keeps the blend's travel
            if self.relative:
                half = 0.5 * T
                self.shift = tuple(s + half * v for s, v in zip(self.shift or (0.0,) * len(qd),
                                                                self.dv))
                qd = tuple(a + half * v for a, v in zip(qd, self.dv))
            self.dv = self.dq = ()
            return qd, qd_dot, qd_ddot
        u = max(u, 0.0)
        dv = self.dv or (0.0,) * len(qd)
        if self.relative:
            s, ds, integral = quintic(u)
            qd = tuple(a + v * T * integral for a, v in zip(qd, dv))
            qd_dot = tuple(a + v * (1.0 - s) for a, v in zip(qd_dot, dv))
            qd_ddot = tuple(a - v * ds / T for a, v in zip(qd_ddot, dv))
        else:
            s, ds, _ = quintic(u)
            dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
            h, dh, ddh = _hermite_v(u)
            dq = self.dq or (0.0,) * len(qd)
            qd = tuple(a + p * (1.0 - s) + v * T * h for a, p, v in zip(qd, dq, dv))
            qd_dot = tuple(a - p * ds / T + v * dh for a, p, v in zip(qd_dot, dq, dv))
            qd_ddot = tuple(a - p * dds / (T * T) + v * ddh / T
                            for a, p, v in zip(qd_ddot, dq, dv))
        return qd, qd_dot, qd_ddot


def wheel_rates(v: float, omega: float, wheel_radius: float,
                track_width: float) -> tuple[float, float]:
    """Wheel rates (right, left) [rad/s] of the base velocity ``(v, omega)``, eq. (S)."""
    half = 0.5 * track_width * omega
    return (v + half) / wheel_radius, (v - half) / wheel_radius


class VelocityReference:
    """Wheel rates that follow a target within a maximum acceleration; angles integrate them."""

    relative = True

    def __init__(self, max_acceleration: float, n: int = 2) -> None:
        self.max_acceleration = max_acceleration
        self.target = (0.0,) * n
        self._t: float | None = None
        self._q = [0.0] * n
        self._rate = [0.0] * n
        self._accel = (0.0,) * n

    def set_target(self, rates: Sequence[float]) -> None:
        """Set the wheel rates to reach [rad/s] (zero: come to rest)."""
        rates = tuple(float(r) for r in rates)
        if len(rates) != len(self.target) or not all(map(math.isfinite, rates)):
            raise ParameterError('target', list(rates), f'must be {len(self.target)} finite '
                                                        'wheel rates')
        self.target = rates

    def sample(self, t: float):
        """Return the reference at ``t``, advanced from the last call with the current target."""
        if self._t is None:
            self._t = t
        dt = t - self._t
        if dt > 0.0:
            step = self.max_acceleration * dt
            new = [r + min(max(g - r, -step), step) for r, g in zip(self._rate, self.target)]
            self._accel = tuple((b - a) / dt for a, b in zip(self._rate, new))
            self._q = [q + 0.5 * dt * (a + b) for q, a, b in zip(self._q, self._rate, new)]
            self._rate = new
            self._t = t
        return tuple(self._q), tuple(self._rate), self._accel


class JointTrajectoryReference:
    """
    Wheel angles (absolute, as the encoders read them) from timed points.

    Until a trajectory arrives, and after its last point, the reference holds where it is.
    ``follow(t_now, times, positions, velocities)`` starts a trajectory at trajectory time
    ``t_now``: a cubic Hermite segment from the current reference to each point in turn
    (``times`` after ``t_now``, increasing; rates by finite differences where none are given).
    """

    relative = False

    def __init__(self, n: int = 2) -> None:
        self.n = n
        self._knots: list[tuple[float, tuple[float, ...], tuple[float, ...]]] = []
        self._hold: tuple[float, ...] | None = None
        self._last = None

    def start_at(self, q: Sequence[float]) -> None:
        """Hold at ``q`` (the wheels' first reading) until a trajectory comes."""
        self._hold = tuple(q)
        self._knots = []

    def follow(self, t_now: float, times: Sequence[float],
               positions: Sequence[Sequence[float]],
               velocities: Sequence[Sequence[float]] | None = None) -> None:
        """Track the points ``(times[i] after t_now, positions[i], velocities[i])``."""
        if not times or len(times) != len(positions):
            raise ParameterError('points', len(times),
                                 'need one or more points, each with a time and positions')
        if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0.0:
            raise ParameterError('time_from_start', list(times), 'must increase from >= 0')
        for p in positions:
            if len(p) != self.n or not all(map(math.isfinite, p)):
                raise ParameterError('positions', list(p), f'need {self.n} finite angles')
        q0, v0, _ = self.sample(t_now)
        pts = [(t_now, q0)] + [(t_now + t, tuple(p)) for t, p in zip(times, positions)]
        vels: list[tuple[float, ...]] = [v0]
        for i in range(1, len(pts)):
            given = velocities[i - 1] if velocities and len(velocities[i - 1]) == self.n \
                else None
            if given is not None and all(map(math.isfinite, given)):
                vels.append(tuple(given))
            elif i == len(pts) - 1:
                vels.append((0.0,) * self.n)               # come to rest on the last point
            else:                                          # central difference
                (ta, qa), (tb, qb) = pts[i - 1], pts[i + 1]
                vels.append(tuple((b - a) / (tb - ta) for a, b in zip(qa, qb)))
        self._knots = [(t, q, v) for (t, q), v in zip(pts, vels)]

    def sample(self, t: float):
        """Return the reference at ``t``: on the current segment, or holding."""
        knots = self._knots
        zero = (0.0,) * self.n
        if not knots:
            return (self._hold or zero), zero, zero
        if t >= knots[-1][0]:
            return knots[-1][1], zero, zero
        i = max(0, bisect.bisect_right([k[0] for k in knots], t) - 1)
        (ta, qa, va), (tb, qb, vb) = knots[i], knots[i + 1]
        h = tb - ta
        s = (t - ta) / h
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
        q = tuple(h00 * a + h10 * h * c + h01 * b + h11 * h * d
                  for a, b, c, d in zip(qa, qb, va, vb))
        v = tuple((d00 * a + d01 * b) / h + d10 * c + d11 * d
                  for a, b, c, d in zip(qa, qb, va, vb))
        acc = tuple((e00 * a + e01 * b) / (h * h) + (e10 * c + e11 * d) / h
                    for a, b, c, d in zip(qa, qb, va, vb))
        return q, v, acc
