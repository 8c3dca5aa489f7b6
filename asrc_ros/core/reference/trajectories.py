"""
Desired wheel trajectories ``q_R^d(t) = [theta_r^d, theta_l^d]`` with their first two derivatives.

- :class:`Circle`: the paper's experiment, ``theta_r^d = 4t + pi/10``, ``theta_l^d = 3t + pi/10``:
  two fixed, different wheel speeds drive a circle (Section III-A).
- :class:`Straight`: equal wheel speeds.
- :class:`LawnMower`: the paper's 'approximated square-wave velocity profile' (Section III): a
  common speed with a differential speed that is a square wave of alternating sign, its edges
  smoothed by a cubic smoothstep so that ``q_ddot^d`` stays bounded; each pulse turns the robot
  by exactly 180 degrees, alternately left and right.

Each trajectory's :meth:`sample` returns ``(q_d, q_d_dot, q_d_ddot)`` as tuples of two floats.
They are wheel-angle trajectories: a wheel's angle counts from wherever its encoder started,
so a trajectory shifted by a constant angle describes the same motion (``relative = True``);
the control session uses that to start the trajectory from the wheels' first reading and to
re-anchor it after a fault (:mod:`asrc_ros.core.loop.session`).

:class:`TrajectoryParams` holds the parameters of all of them (``trajectory.*``), with their
ranges; :func:`make_trajectory` builds the one named by ``trajectory.kind``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

from ..params.checks import from_values, param, validate_fields
from ..params.checks import number as _num
from ..params.checks import vector
from ..params.errors import ParameterError
from ..params.paper import TRACK_WIDTH, WHEEL_RADIUS

__all__ = ['Circle', 'Straight', 'LawnMower', 'Sinusoid', 'Trajectory', 'TrajectoryParams',
           'make_trajectory', 'check_joints', 'WHEEL_TRAJECTORIES']

Sample = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


def _pair(name: str, value) -> tuple[float, float]:
    """[right, left]; one number means both."""
    right, left = vector(name, value, 2)
    return right, left


@dataclass(frozen=True)
class Circle:
    """Constant wheel speeds ``rates`` [rad/s] from ``offset`` [rad]: the paper's circle."""

    rates: tuple[float, float] = (4.0, 3.0)
    offset: tuple[float, float] = (math.pi / 10, math.pi / 10)
    #: a wheel-angle trajectory: shifting it by a constant angle gives the same motion
    relative = True

    def __post_init__(self) -> None:
        object.__setattr__(self, 'rates', _pair('trajectory.circle_rates', self.rates))
        object.__setattr__(self, 'offset', _pair('trajectory.offset', self.offset))

    def sample(self, t: float) -> Sample:
        """Return ``(q_d, q_d_dot, q_d_ddot)`` at time ``t``."""
        (wr, wl), (o_r, o_l) = self.rates, self.offset
        return (wr * t + o_r, wl * t + o_l), (wr, wl), (0.0, 0.0)


@dataclass(frozen=True)
class Straight(Circle):
    """Equal wheel speeds ``rate`` [rad/s]: a straight line."""

    rate: float = 3.0

    def __post_init__(self) -> None:
        rate = _num('trajectory.straight_rate', self.rate)
        object.__setattr__(self, 'rate', rate)
        object.__setattr__(self, 'rates', (rate, rate))
        object.__setattr__(self, 'offset', _pair('trajectory.offset', self.offset))


def _smooth_pulse(t: float, width: float, ramp: float) -> tuple[float, float, float]:
    """
    Return unit pulse on ``[0, width]`` with smoothstep edges of length ``ramp``.

    Returns the pulse's integral from 0 to ``t``, its value and its derivative at ``t``.
    """
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    area = width - ramp                      # each edge contributes ramp / 2
    if t >= width:
        return area, 0.0, 0.0
    if t < ramp:                             # rising edge: s(u) = 3u^2 - 2u^3
        u = t / ramp
        return ramp * (u ** 3 - 0.5 * u ** 4), 3 * u * u - 2 * u ** 3, (6 * u - 6 * u * u) / ramp
    if t <= width - ramp:                    # plateau
        return 0.5 * ramp + (t - ramp), 1.0, 0.0
    u = (width - t) / ramp                   # falling edge, mirrored
    return (area - ramp * (u ** 3 - 0.5 * u ** 4), 3 * u * u - 2 * u ** 3,
            -(6 * u - 6 * u * u) / ramp)


@dataclass(frozen=True)
class LawnMower:
    """
    Lawn-mower path: straight legs joined by alternating 180-degree turns.

    Wheel speeds are ``rate +- delta(t)`` where ``delta`` is a smoothed square wave: zero for
    ``leg_time``, ``+delta_max`` for a turn of ``turn_time`` (left), zero, ``-delta_max`` (right).
    ``delta_max = pi b / (2 r_w (turn_time - ramp_time))`` makes each turn exactly 180 degrees.
    """

    rate: float = 3.0
    leg_time: float = 6.0
    turn_time: float = 3.0
    ramp_time: float = 0.5
    wheel_radius: float = WHEEL_RADIUS
    track_width: float = TRACK_WIDTH
    offset: tuple[float, float] = (math.pi / 10, math.pi / 10)
    relative = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, 'rate', _num('trajectory.lawnmower_rate', self.rate))
        set_(self, 'leg_time', _num('trajectory.lawnmower_leg_time', self.leg_time,
                                    nonnegative=True))
        set_(self, 'turn_time', _num('trajectory.lawnmower_turn_time', self.turn_time,
                                     positive=True))
        ramp = _num('trajectory.lawnmower_ramp_time', self.ramp_time, positive=True)
        if 2 * ramp > self.turn_time:
            raise ParameterError('trajectory.lawnmower_ramp_time', ramp,
                                 'must be <= trajectory.lawnmower_turn_time / 2 = '
                                 f'{self.turn_time / 2:g}')
        set_(self, 'ramp_time', ramp)
        set_(self, 'wheel_radius', _num('wheel_radius', self.wheel_radius, positive=True))
        set_(self, 'track_width', _num('track_width', self.track_width, positive=True))
        set_(self, 'offset', _pair('trajectory.offset', self.offset))

    @property
    def delta_max(self) -> float:
        """Differential wheel speed of a turn [rad/s]."""
        return math.pi * self.track_width / (
            2.0 * self.wheel_radius * (self.turn_time - self.ramp_time))

    @property
    def period(self) -> float:
        """Two legs and two turns."""
        return 2.0 * (self.leg_time + self.turn_time)

    def sample(self, t: float) -> Sample:
        """Return ``(q_d, q_d_dot, q_d_ddot)`` at time ``t``."""
        tau = math.fmod(t, self.period) if t >= 0.0 else 0.0
        half = self.leg_time + self.turn_time
        left = _smooth_pulse(tau - self.leg_time, self.turn_time, self.ramp_time)
        right = _smooth_pulse(tau - half - self.leg_time, self.turn_time, self.ramp_time)
        dm = self.delta_max
        # integral of delta over whole periods is zero (a left and a right turn)
        d_int = dm * (left[0] - right[0])
        d_val = dm * (left[1] - right[1])
        d_der = dm * (left[2] - right[2])
        w = self.rate
        o_r, o_l = self.offset
        return ((w * t + d_int + o_r, w * t - d_int + o_l), (w + d_val, w - d_val),
                (d_der, -d_der))


Trajectory = Union[Circle, Straight, LawnMower, 'Sinusoid']


#: the group of the trajectory's parameters: ``trajectory.kind``, ``trajectory.offset`` ...
GROUP = 'trajectory'
#: the kinds that drive a differential drive's wheels, (right, left)
WHEEL_TRAJECTORIES = ('circle', 'lawnmower', 'straight')


@dataclass(frozen=True)
class TrajectoryParams:
    """The parameters of the controller's reference and its trajectories, with ranges."""

    kind: str = param('circle', 'string', 'Desired trajectory (reference: internal): the '
                      'wheels\' circle, straight line or lawn mower, or joint sinusoids.',
                      choices=('circle', 'lawnmower', 'straight', 'sinusoid'))
    offset: tuple[float, ...] = param(
        (math.pi / 10, math.pi / 10), 'double_array', 'Wheels: q^d(0) - q(0), where the '
        "trajectory starts relative to the wheels' first reading (the paper: pi/10, the robot "
        'at 0); sinusoid: q^d(0), absolute. 1 value or one per joint.', lo=-100.0, hi=100.0,
        unit='rad')
    sinusoid_amplitude: tuple[float, ...] = param(
        (0.6, 0.8), 'double_array', 'Sinusoid: q^d_i = offset_i + amplitude_i (1 - cos(2 pi '
        'f_i t)), from rest at the offset.', lo=-10.0, hi=10.0, unit='rad')
    sinusoid_frequency: tuple[float, ...] = param(
        (0.2, 0.3), 'double_array', 'Sinusoid: f_i.', lo=0.0, hi=100.0, unit='Hz')
    circle_rates: tuple[float, float] = param(
        (4.0, 3.0), 'double_array', 'Circle: wheel speeds (right, left).', lo=-50.0, hi=50.0,
        size=2, unit='rad/s')
    straight_rate: float = param(3.0, 'double', 'Straight line: wheel speed.', lo=-50.0,
                                 hi=50.0, unit='rad/s')
    lawnmower_rate: float = param(3.0, 'double', 'Lawn mower: common wheel speed.', lo=-50.0,
                                  hi=50.0, unit='rad/s')
    lawnmower_leg_time: float = param(6.0, 'double', 'Lawn mower: straight leg.', lo=0.0,
                                      hi=3600.0, unit='s')
    lawnmower_turn_time: float = param(3.0, 'double', 'Lawn mower: 180-degree turn.', lo=1e-3,
                                       hi=3600.0, unit='s')
    lawnmower_ramp_time: float = param(0.5, 'double', 'Lawn mower: smoothed edge.', lo=1e-3,
                                       hi=1800.0, unit='s')

    def __post_init__(self) -> None:
        validate_fields(self)
        if 2 * self.lawnmower_ramp_time > self.lawnmower_turn_time:
            raise ParameterError('lawnmower_ramp_time', self.lawnmower_ramp_time,
                                 'must be <= lawnmower_turn_time / 2 = '
                                 f'{self.lawnmower_turn_time / 2:g}')

    @classmethod
    def from_values(cls, values: dict) -> 'TrajectoryParams':
        """From a node's parameters (``trajectory.kind`` ...), ignoring the others."""
        return from_values(cls, values, GROUP)


@dataclass(frozen=True)
class Sinusoid:
    """
    Joint sinusoids from rest: ``q^d_i(t) = offset_i + amplitude_i (1 - cos(2 pi f_i t))``.

    Absolute joint angles (an arm's), not relative to the first reading.
    """

    offset: tuple[float, ...]
    amplitude: tuple[float, ...]
    frequency: tuple[float, ...]
    relative = False

    def sample(self, t: float):
        """Return ``(q_d, q_d_dot, q_d_ddot)`` at time ``t``."""
        q, v, a = [], [], []
        for o, amp, f in zip(self.offset, self.amplitude, self.frequency):
            w = 2.0 * math.pi * f
            c, s = math.cos(w * t), math.sin(w * t)
            q.append(o + amp * (1.0 - c))
            v.append(amp * w * s)
            a.append(amp * w * w * c)
        return tuple(q), tuple(v), tuple(a)


def _per_joint(name: str, value: tuple[float, ...], n: int) -> tuple[float, ...]:
    if len(value) == 1:
        return value * n
    if len(value) != n:
        raise ParameterError(name, list(value), f'must have 1 or {n} entries, one per joint')
    return value


def check_joints(p: TrajectoryParams, n: int) -> None:
    """Check that every per-joint parameter has 1 or ``n`` entries.

    Whichever trajectory is in use: a value the other kind would refuse is refused now, not when it
    is switched to.
    """
    for name in ('offset', 'sinusoid_amplitude', 'sinusoid_frequency'):
        _per_joint(f'trajectory.{name}', getattr(p, name), n)


def make_trajectory(params: TrajectoryParams | dict, *, n: int = 2,
                    wheel_radius: float = WHEEL_RADIUS,
                    track_width: float = TRACK_WIDTH) -> Trajectory:
    """Build the trajectory named by ``params.kind`` (or a node's parameters') for ``n`` joints.

    The wheels' trajectories need ``n = 2``.
    """
    p = params if isinstance(params, TrajectoryParams) else TrajectoryParams.from_values(params)
    if p.kind != 'sinusoid' and n != 2:
        raise ParameterError('trajectory.kind', p.kind, f'drives two wheels; this controller '
                             f'has {n} joints (sinusoid: any number)')
    check_joints(p, n)
    if p.kind == 'sinusoid':
        return Sinusoid(_per_joint('trajectory.offset', p.offset, n),
                        _per_joint('trajectory.sinusoid_amplitude', p.sinusoid_amplitude, n),
                        _per_joint('trajectory.sinusoid_frequency', p.sinusoid_frequency, n))
    if p.kind == 'circle':
        return Circle(rates=p.circle_rates, offset=p.offset)
    if p.kind == 'straight':
        return Straight(rate=p.straight_rate, offset=p.offset)
    return LawnMower(rate=p.lawnmower_rate, leg_time=p.lawnmower_leg_time,
                     turn_time=p.lawnmower_turn_time, ramp_time=p.lawnmower_ramp_time,
                     wheel_radius=wheel_radius, track_width=track_width,
                     offset=p.offset)
