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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .checks import number as _num
from .checks import vector
from .errors import ParameterError

__all__ = ['Circle', 'Straight', 'LawnMower', 'Trajectory', 'make_trajectory']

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

    def __post_init__(self) -> None:
        object.__setattr__(self, 'rates', _pair('circle_rates', self.rates))
        object.__setattr__(self, 'offset', _pair('trajectory_offset', self.offset))

    def sample(self, t: float) -> Sample:
        """Return ``(q_d, q_d_dot, q_d_ddot)`` at time ``t``."""
        (wr, wl), (o_r, o_l) = self.rates, self.offset
        return (wr * t + o_r, wl * t + o_l), (wr, wl), (0.0, 0.0)


@dataclass(frozen=True)
class Straight(Circle):
    """Equal wheel speeds ``rate`` [rad/s]: a straight line."""

    rate: float = 3.0

    def __post_init__(self) -> None:
        rate = _num('straight_rate', self.rate)
        object.__setattr__(self, 'rate', rate)
        object.__setattr__(self, 'rates', (rate, rate))
        object.__setattr__(self, 'offset', _pair('trajectory_offset', self.offset))


def _smooth_pulse(t: float, width: float, ramp: float) -> tuple[float, float, float]:
    """
    Unit pulse on ``[0, width]`` with smoothstep edges of length ``ramp``.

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
    return area - ramp * (u ** 3 - 0.5 * u ** 4), 3 * u * u - 2 * u ** 3, -(6 * u - 6 * u * u) / ramp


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
    wheel_radius: float = 0.097
    track_width: float = 0.381
    offset: tuple[float, float] = (math.pi / 10, math.pi / 10)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, 'rate', _num('lawnmower_rate', self.rate))
        set_(self, 'leg_time', _num('lawnmower_leg_time', self.leg_time, nonnegative=True))
        set_(self, 'turn_time', _num('lawnmower_turn_time', self.turn_time, positive=True))
        ramp = _num('lawnmower_ramp_time', self.ramp_time, positive=True)
        if 2 * ramp > self.turn_time:
            raise ParameterError('lawnmower_ramp_time', ramp,
                                 f'must be <= lawnmower_turn_time / 2 = {self.turn_time / 2:g}')
        set_(self, 'ramp_time', ramp)
        set_(self, 'wheel_radius', _num('wheel_radius', self.wheel_radius, positive=True))
        set_(self, 'track_width', _num('track_width', self.track_width, positive=True))
        set_(self, 'offset', _pair('trajectory_offset', self.offset))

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


Trajectory = Circle | Straight | LawnMower


def make_trajectory(values: dict, *, wheel_radius: float = 0.097,
                    track_width: float = 0.381) -> Trajectory:
    """Build the trajectory named by ``values['trajectory']`` from flat parameters."""
    kind = values.get('trajectory', 'circle')
    offset = values.get('trajectory_offset', (math.pi / 10, math.pi / 10))
    if kind == 'circle':
        return Circle(rates=values.get('circle_rates', (4.0, 3.0)), offset=offset)
    if kind == 'straight':
        return Straight(rate=values.get('straight_rate', 3.0), offset=offset)
    if kind == 'lawnmower':
        return LawnMower(rate=values.get('lawnmower_rate', 3.0),
                         leg_time=values.get('lawnmower_leg_time', 6.0),
                         turn_time=values.get('lawnmower_turn_time', 3.0),
                         ramp_time=values.get('lawnmower_ramp_time', 0.5),
                         wheel_radius=wheel_radius, track_width=track_width, offset=offset)
    raise ParameterError('trajectory', kind, "must be one of ['circle', 'lawnmower', 'straight']")
