"""
A simulated Pioneer 3: the paper's reduced-order wheeled-robot dynamics, eq. (sys w2)::

    M_R q_R_ddot + f(q_R_dot) + d_s = tau / kappa

with ``M_R = [[k1, k2], [k2, k1]]`` from ``(m, I_bar, I_w, r_w, b, d)`` exactly as eq. (new m)::

    k1 = I_w + (I_bar + m (b^2/4 - d^2)) r_w^2 / b^2
    k2 = (m (b^2/4 + d^2) - I_bar) r_w^2 / b^2

- ``tau`` is the controller's command in the paper's torque units; ``kappa``
  (``torque_units_per_nm``) converts it to wheel torque in N m. The paper's gains act on a
  command of tens of units, far more than a Pioneer's wheel torque in N m; ``kappa`` is the
  calibration that makes the 20 ms sampled loop behave (README, 'Calibration').
- ``f``: viscous + Coulomb friction per wheel, smooth through zero (``tanh``), with an optional
  Stribeck term; the Coulomb part is rolling resistance and scales with the robot's weight.
- ``d_s``: a bounded disturbance, ``A_r sin(2 pi f_r t)`` and ``A_l cos(2 pi f_l t)``.
- Slip: each wheel's ground contact moves by ``(1 - kappa_i)`` of its turn, the slip ratio
  ``kappa_i = min(slip_ratio + slip_per_nm |tau_i / kappa|, slip_max)``; the ground-truth pose
  follows the contact, the encoders the wheel.
- Payload: ``payload_mass`` is put on the deck at ``payload_first_on``, kept ``payload_on_time``,
  removed for ``payload_off_time``, and so on; each time at the next of ``payload_positions``
  (metres ahead of the axle midpoint, on the centre line), so ``m``, ``I_bar``, ``d`` and
  ``M_R`` change. The wheel rates are continuous through a change.
- Encoders: ``encoder_ppr`` lines, ``encoder_quadrature`` edges per line, on the motor shaft
  behind ``gear_ratio``; velocities are count differences over the last sample period, as the
  robot's controller reports them.

The wheel rates are integrated by classical Runge-Kutta at a fixed step (``integration_rate_hz``,
at least 1 kHz) with the command held over the control period (zero-order hold); ``d_s`` and
the payload are held over each integration step. The ground-truth pose is advanced at every
integration step on exact arcs.

Usage::

    plant = Pioneer3(PlantParams())
    q, w = plant.measure()        # encoder angles and rates at plant.t
    plant.step(tau, 0.02)         # hold tau for one control period
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple, Sequence

from .checks import number as _num
from .checks import vector
from .errors import InputError, ParameterError
from .odometry import Pose

__all__ = ['PlantParams', 'Pioneer3', 'MassProperties', 'mass_properties', 'mass_matrix']

#: a payload further than this from the axle midpoint is off the Pioneer's deck [m]
DECK_HALF_LENGTH = 0.3


@dataclass(frozen=True)
class PlantParams:
    """
    The simulated Pioneer 3; the defaults are the default profile, ``config/pioneer3.yaml``.

    Every field is documented, with its reasoning, in that file.
    """

    wheel_radius: float = 0.097
    track_width: float = 0.381
    cm_offset: float = 0.02
    base_mass: float = 9.0
    base_inertia: float = 0.264
    wheel_inertia: float = 0.012
    torque_units_per_nm: float = 300.0
    viscous_friction: float = 0.02
    coulomb_friction: float = 0.1
    stribeck_friction: float = 0.007
    stribeck_velocity: float = 0.1
    friction_smoothing_velocity: float = 0.01
    slip_ratio: float = 0.005
    slip_per_nm: float = 0.02
    slip_max: float = 0.2
    disturbance_amplitude: tuple[float, float] = (0.007, 0.007)
    disturbance_frequency: tuple[float, float] = (0.5, 0.3)
    payload_mass: float = 3.5
    payload_inertia: float = 0.03
    payload_first_on: float = 5.0
    payload_on_time: float = 5.0
    payload_off_time: float = 5.0
    payload_positions: tuple[float, ...] = (0.10, -0.12, 0.0, 0.15, -0.05)
    encoder_ppr: int = 500
    encoder_quadrature: int = 4
    gear_ratio: float = 38.3
    integration_rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ('wheel_radius', 'track_width', 'base_mass', 'base_inertia', 'wheel_inertia',
                     'torque_units_per_nm', 'stribeck_velocity', 'friction_smoothing_velocity',
                     'gear_ratio'):
            set_(self, name, _num(name, getattr(self, name), positive=True))
        for name in ('viscous_friction', 'coulomb_friction', 'stribeck_friction', 'slip_per_nm',
                     'payload_mass', 'payload_inertia', 'payload_first_on', 'payload_on_time',
                     'payload_off_time'):
            set_(self, name, _num(name, getattr(self, name), nonnegative=True))
        set_(self, 'cm_offset', _num('cm_offset', self.cm_offset))
        set_(self, 'slip_max', _num('slip_max', self.slip_max, nonnegative=True, at_most=0.9))
        set_(self, 'slip_ratio', _num('slip_ratio', self.slip_ratio, nonnegative=True,
                                      at_most=self.slip_max))
        set_(self, 'disturbance_amplitude',
             vector('disturbance_amplitude', self.disturbance_amplitude, 2))
        set_(self, 'disturbance_frequency',
             vector('disturbance_frequency', self.disturbance_frequency, 2, nonnegative=True))
        set_(self, 'payload_positions', vector('payload_positions', self.payload_positions, None))
        for x in self.payload_positions:
            if abs(x) > DECK_HALF_LENGTH:
                raise ParameterError('payload_positions', self.payload_positions,
                                     f'every entry must be on the deck, within '
                                     f'+-{DECK_HALF_LENGTH:g} m of the axle')
        if self.payload_mass > 0.0 and self.payload_on_time + self.payload_off_time <= 0.0:
            raise ParameterError('payload_on_time', self.payload_on_time,
                                 'payload_on_time + payload_off_time must be > 0')
        for name in ('encoder_ppr', 'encoder_quadrature'):
            value = _num(name, getattr(self, name), positive=True, integer=True)
            set_(self, name, int(value))
        rate = _num('integration_rate_hz', self.integration_rate_hz)
        if rate < 1000.0:
            raise ParameterError('integration_rate_hz', rate, 'must be >= 1000')
        set_(self, 'integration_rate_hz', rate)

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per wheel revolution."""
        return self.encoder_ppr * self.encoder_quadrature * self.gear_ratio

    @classmethod
    def from_values(cls, values: dict) -> 'PlantParams':
        """Build from a flat mapping, ignoring names that are not plant parameters."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})


class MassProperties(NamedTuple):
    """Rigid-body properties of the robot with or without the payload."""

    m: float        #: total mass [kg]
    I_bar: float    #: the paper's I_bar [kg m^2]
    d: float        #: CM ahead of the axle midpoint [m]


def mass_properties(p: PlantParams, payload_x: float | None) -> MassProperties:
    """
    ``(m, I_bar, d)`` of the robot, with the payload at ``payload_x`` (None: no payload).

    ``I_bar`` is the value for which eq. (new m) equals the rigid body's kinetic energy:
    ``S^T M S`` of eq. (sys w1) puts ``I_bar - m d^2`` on ``phi_dot^2`` while the body's yaw
    inertia about the axle midpoint is ``J = I_cm + m d^2``, so ``I_bar = J + m d^2``.
    """
    m, d = p.base_mass, p.cm_offset
    j_axle = p.base_inertia + m * d * d
    if payload_x is not None and p.payload_mass > 0.0:
        mp = p.payload_mass
        d = (m * d + mp * payload_x) / (m + mp)
        j_axle += p.payload_inertia + mp * payload_x * payload_x
        m += mp
    return MassProperties(m=m, I_bar=j_axle + m * d * d, d=d)


def mass_matrix(m: float, I_bar: float, I_w: float, r: float, b: float,
                d: float) -> tuple[float, float]:
    """``(k1, k2)`` of ``M_R = [[k1, k2], [k2, k1]]``, eq. (new m)."""
    rb2 = r * r / (b * b)
    k1 = I_w + (I_bar + m * (b * b / 4 - d * d)) * rb2                 # eq. (new m)
    k2 = (m * (b * b / 4 + d * d) - I_bar) * rb2                       # eq. (new m)
    return k1, k2


class Pioneer3:
    """
    The simulated robot: wheel dynamics, slip, payload schedule, encoders, ground-truth pose.

    Parameters
    ----------
    params : PlantParams
        The plant profile.
    pose0 : Pose
        Initial pose of the axle midpoint.

    """

    def __init__(self, params: PlantParams | None = None,
                 pose0: Pose = Pose(0.0, 0.0, 0.0)) -> None:
        self.params = params if params is not None else PlantParams()
        self._pose0 = pose0
        self.reset()

    def set_params(self, params: PlantParams) -> None:
        """
        Take a new profile from now on, keeping the state (time, wheels, pose, payload).

        The encoder and the integration rate cannot change while running.
        """
        for name in ('encoder_ppr', 'encoder_quadrature', 'gear_ratio', 'integration_rate_hz'):
            if getattr(params, name) != getattr(self.params, name):
                raise ParameterError(name, getattr(params, name), 'cannot change while running')
        self.params = params
        self._derive()
        self._set_mass(self.payload_x)

    def _derive(self) -> None:
        p = self.params
        self._step = 1.0 / p.integration_rate_hz
        self._cv = p.viscous_friction
        self._fs = p.stribeck_friction
        self._inv_vs = 1.0 / p.stribeck_velocity
        self._inv_ve = 1.0 / p.friction_smoothing_velocity

    def reset(self) -> None:
        """Back to rest at ``t = 0``, wheels at 0, no payload."""
        p = self.params
        self.t = 0.0
        self.q = [0.0, 0.0]          # true wheel angles [rad]
        self.w = [0.0, 0.0]          # true wheel rates [rad/s]
        self.x, self.y, self.phi = self._pose0   # ground truth, axle midpoint
        self.tau_applied = [0.0, 0.0]
        self.slip = [0.0, 0.0]
        self._cpr_per_rad = p.counts_per_rev / (2.0 * math.pi)
        self._meas_t = 0.0
        self._meas_counts = self.counts
        self._meas_w = [0.0, 0.0]
        self._derive()
        self._payload_index = -1     # how many times the payload has been put on, minus one
        self._payload_on = False
        self._set_mass(None)
        self._next_switch = p.payload_first_on if p.payload_mass > 0.0 else math.inf

    # -- payload --------------------------------------------------------------------------

    @property
    def payload_on(self) -> bool:
        """Whether the payload is on the deck."""
        return self._payload_on

    @property
    def payload_x(self) -> float | None:
        """Deck position of the payload [m ahead of the axle], or None."""
        if not self._payload_on:
            return None
        positions = self.params.payload_positions
        return positions[self._payload_index % len(positions)]

    def _set_mass(self, payload_x: float | None) -> None:
        p = self.params
        self.mass = mass_properties(p, payload_x)
        k1, k2 = mass_matrix(self.mass.m, self.mass.I_bar, p.wheel_inertia, p.wheel_radius,
                             p.track_width, self.mass.d)
        self.k1, self.k2 = k1, k2
        det = k1 * k1 - k2 * k2
        self._minv = (k1 / det, -k2 / det)
        self._coulomb = fc = p.coulomb_friction * self.mass.m / p.base_mass
        # Beyond _w_sat the friction is exactly c_v w +- F_c in IEEE doubles: tanh(x) == 1.0
        # for x >= 19.07, and F_c + F_s exp(-(w/v_s)^2) == F_c once the Stribeck term is below
        # half an ulp of F_c (a test checks this bit for bit).
        sat = 19.1 * p.friction_smoothing_velocity
        if p.stribeck_friction > 0.0:
            tiny = 0.25 * math.ulp(fc) if fc > 0.0 else 5e-324
            sat = max(sat, 1.01 * p.stribeck_velocity
                      * math.sqrt(max(math.log(p.stribeck_friction / tiny), 0.0)))
        self._w_sat = sat

    def _switch_payload(self) -> None:
        p = self.params
        if self._payload_on:
            self._payload_on = False
            self._next_switch += p.payload_off_time
        else:
            self._payload_on = True
            self._payload_index += 1
            self._next_switch += p.payload_on_time
        self._set_mass(self.payload_x)

    # -- sensing --------------------------------------------------------------------------

    @property
    def counts(self) -> tuple[int, int]:
        """Encoder counts of both wheels."""
        c = self._cpr_per_rad
        return (math.floor(self.q[0] * c), math.floor(self.q[1] * c))

    def measure(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """
        Encoder angles and rates at the current time.

        The rates are the count differences since the previous call divided by the time since
        it, as the robot's firmware reports them (zero at the first call, the robot at rest).
        """
        counts = self.counts
        rad = 1.0 / self._cpr_per_rad
        dt = self.t - self._meas_t
        if dt > 0.0:
            self._meas_w = [(counts[0] - self._meas_counts[0]) * rad / dt,
                            (counts[1] - self._meas_counts[1]) * rad / dt]
            self._meas_t = self.t
            self._meas_counts = counts
        return (counts[0] * rad, counts[1] * rad), (self._meas_w[0], self._meas_w[1])

    def friction(self, w: float) -> float:
        """
        Friction torque [N m] of one wheel at rate ``w`` with the current payload.

        ``f(w) = c_v w + (F_c + F_s exp(-(w / v_s)^2)) tanh(w / v_eps)``, the Coulomb part
        ``F_c`` scaled by the robot's weight.
        """
        coulomb = self._coulomb + self._fs * math.exp(-(w * self._inv_vs) ** 2)
        return self._cv * w + coulomb * math.tanh(w * self._inv_ve)

    def _friction_fast(self, w: float) -> float:
        """:meth:`friction` with the shortcut :meth:`step` uses; equal to it bit for bit."""
        cv, fc, sat = self._cv, self._coulomb, self._w_sat
        return cv * w + fc if w > sat else (cv * w - fc if w < -sat else self.friction(w))

    def disturbance(self, t: float) -> tuple[float, float]:
        """``d_s(t)`` [N m]."""
        (a_r, a_l), (f_r, f_l) = self.params.disturbance_amplitude, \
            self.params.disturbance_frequency
        return (a_r * math.sin(2.0 * math.pi * f_r * t), a_l * math.cos(2.0 * math.pi * f_l * t))

    @property
    def pose(self) -> Pose:
        """Ground-truth pose of the reference point ``cm_offset`` ahead of the axle."""
        d = self.params.cm_offset
        return Pose(self.x + d * math.cos(self.phi), self.y + d * math.sin(self.phi), self.phi)

    # -- dynamics -------------------------------------------------------------------------

    def step(self, tau: Sequence[float], dt: float) -> None:
        """
        Hold the command ``tau`` (paper units) for ``dt`` seconds and integrate.

        ``dt`` is split into the fewest equal steps not longer than ``1 / integration_rate_hz``;
        each is one classical Runge-Kutta step of eq. (sys w2), ``d_s`` evaluated at the stage
        times.
        """
        tau_r, tau_l = float(tau[0]), float(tau[1])
        if not (math.isfinite(tau_r) and math.isfinite(tau_l)):
            raise InputError(f'tau = {list(tau)}: every entry must be finite')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f'dt = {dt!r}: must be a finite number > 0')
        p = self.params
        n_sub = max(1, math.ceil(dt / self._step - 1e-9))
        h = dt / n_sub
        kappa = p.torque_units_per_nm
        u_r, u_l = tau_r / kappa, tau_l / kappa            # wheel torques [N m]
        self.tau_applied = [tau_r, tau_l]
        slip_r = min(p.slip_ratio + p.slip_per_nm * abs(u_r), p.slip_max)
        slip_l = min(p.slip_ratio + p.slip_per_nm * abs(u_l), p.slip_max)
        self.slip = [slip_r, slip_l]
        gr, gl = 1.0 - slip_r, 1.0 - slip_l
        r, b = p.wheel_radius, p.track_width
        fric = self.friction
        cv = self._cv
        a_r, a_l = p.disturbance_amplitude
        om_r, om_l = 2.0 * math.pi * p.disturbance_frequency[0], \
            2.0 * math.pi * p.disturbance_frequency[1]
        sin, cos = math.sin, math.cos
        qr, ql = self.q
        wr, wl = self.w
        x, y, phi = self.x, self.y, self.phi
        t0 = self.t
        h2, h6 = 0.5 * h, h / 6.0
        # drive minus disturbance, u - d_s(t), at the step's start (reused from the last step)
        pr1, pl1 = u_r - a_r * sin(om_r * t0), u_l - a_l * cos(om_l * t0)
        m11, m12 = self._minv
        fc, sat = self._coulomb, self._w_sat
        next_switch = self._next_switch - 1e-9
        for i in range(n_sub):
            t = t0 + i * h
            if t >= next_switch:
                while t >= self._next_switch - 1e-9:
                    self._switch_payload()
                next_switch = self._next_switch - 1e-9
                m11, m12 = self._minv
                fc, sat = self._coulomb, self._w_sat
            th = t + h2
            pr2, pl2 = u_r - a_r * sin(om_r * th), u_l - a_l * cos(om_l * th)
            te = t0 + (i + 1) * h
            pr4, pl4 = u_r - a_r * sin(om_r * te), u_l - a_l * cos(om_l * te)
            # classical RK4 on the wheel rates: w_dot = M_R^-1 (u - f(w) - d_s)   eq. (sys w2)
            # f(w) inline: beyond +-sat it is exactly c_v w +- F_c (see _w_sat), else the full
            # formula; either way bit for bit the friction() of the model.
            fr = cv * wr + fc if wr > sat else (cv * wr - fc if wr < -sat else fric(wr))
            fl = cv * wl + fc if wl > sat else (cv * wl - fc if wl < -sat else fric(wl))
            ar1 = m11 * (pr1 - fr) + m12 * (pl1 - fl)
            al1 = m12 * (pr1 - fr) + m11 * (pl1 - fl)
            wr2, wl2 = wr + h2 * ar1, wl + h2 * al1
            fr = cv * wr2 + fc if wr2 > sat else (cv * wr2 - fc if wr2 < -sat else fric(wr2))
            fl = cv * wl2 + fc if wl2 > sat else (cv * wl2 - fc if wl2 < -sat else fric(wl2))
            ar2 = m11 * (pr2 - fr) + m12 * (pl2 - fl)
            al2 = m12 * (pr2 - fr) + m11 * (pl2 - fl)
            wr3, wl3 = wr + h2 * ar2, wl + h2 * al2
            fr = cv * wr3 + fc if wr3 > sat else (cv * wr3 - fc if wr3 < -sat else fric(wr3))
            fl = cv * wl3 + fc if wl3 > sat else (cv * wl3 - fc if wl3 < -sat else fric(wl3))
            ar3 = m11 * (pr2 - fr) + m12 * (pl2 - fl)
            al3 = m12 * (pr2 - fr) + m11 * (pl2 - fl)
            wr4, wl4 = wr + h * ar3, wl + h * al3
            fr = cv * wr4 + fc if wr4 > sat else (cv * wr4 - fc if wr4 < -sat else fric(wr4))
            fl = cv * wl4 + fc if wl4 > sat else (cv * wl4 - fc if wl4 < -sat else fric(wl4))
            ar4 = m11 * (pr4 - fr) + m12 * (pl4 - fl)
            al4 = m12 * (pr4 - fr) + m11 * (pl4 - fl)
            dqr = h6 * (wr + 2.0 * (wr2 + wr3) + wr4)
            dql = h6 * (wl + 2.0 * (wl2 + wl3) + wl4)
            wr += h6 * (ar1 + 2.0 * (ar2 + ar3) + ar4)
            wl += h6 * (al1 + 2.0 * (al2 + al3) + al4)
            qr += dqr
            ql += dql
            pr1, pl1 = pr4, pl4
            # ground truth: the contact moves (1 - slip) of the wheel's turn, on an exact arc
            gqr, gql = gr * dqr, gl * dql
            dphi = r * (gqr - gql) / b
            half = 0.5 * dphi
            if -0.02 < half < 0.02:     # sin(half)/half by its series, exact to 1e-15 here
                hh = half * half
                chord = 0.5 * r * (gqr + gql) * (1.0 - hh / 6.0 + hh * hh / 120.0)
            else:
                chord = 0.5 * r * (gqr + gql) * sin(half) / half
            mid = phi + half
            x += chord * cos(mid)
            y += chord * sin(mid)
            phi += dphi
        self.q = [qr, ql]
        self.w = [wr, wl]
        self.x, self.y, self.phi = x, y, phi
        self.t = t0 + dt
        while self.t >= self._next_switch - 1e-9:     # a change due now shows from now on
            self._switch_payload()
