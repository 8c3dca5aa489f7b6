"""
A simulated Pioneer 3: the paper's reduced-order wheeled-robot dynamics, eq. (sys w2):.

    M_R q_R_ddot + f(q_R_dot) + d_s = tau

with ``M_R = [[k1, k2], [k2, k1]]`` from ``(m, I_bar, I_w, r_w, b, d)`` exactly as eq. (new m)::

    k1 = I_w + (I_bar + m (b^2/4 - d^2)) r_w^2 / b^2
    k2 = (m (b^2/4 + d^2) - I_bar) r_w^2 / b^2

- ``tau`` is the wheel torque in N m (SI, as on the wire). The paper's command units are the
  controller's: it divides its law's output by ``command_units_per_nm`` (docs/calibration.md,
  'Calibration').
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
  behind ``gear_ratio``; velocities are count differences over the latest ``velocity_window``
  (the last sample period at 50 Hz), as the robot's controller reports them.
- Motors: a wheel torque beyond ``torque_limit_nm`` is clipped to it.
- ``velocity_coupling`` (default off): the exact reduced dynamics of a CM ``d`` ahead of the
  axle (Fierro and Lewis 1997; Dhaouadi and Abu Hatab 2013), ``M_R q_R_ddot + C_R(q_R_dot)
  q_R_dot + f + d_s = tau`` with ``C_R = (m d r_w^2 / b) phi_dot [[0, 1], [-1, 0]]``,
  ``phi_dot = r_w (w_r - w_l) / b``: skew-symmetric, so ``M_R_dot - 2 C_R`` is too.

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
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from ..params.checks import from_values, joint_names, param, payload_schedule, validate_fields
from .encoders import Encoders
from ..params.errors import AsrcError, InputError, ParameterError
from ..kernels.kernel import Kernel
from .odometry import _SERIES_HALF, Pose, _half_turn, _half_turn_series  # noqa: F401

__all__ = ['PlantParams', 'Pioneer3', 'MassProperties', 'mass_properties', 'mass_matrix',
           'coupling', 'PlantFault']

#: a payload further than this from the axle midpoint is off the Pioneer's deck [m]
DECK_HALF_LENGTH = 0.3


class PlantFault(AsrcError):
    """
    A step left the plant in a state that is not finite.

    The plant has already recovered when this is raised: it is back at its state before the
    step with the wheels stopped, and ``Pioneer3.faults`` counts the event.
    """


@dataclass(frozen=True)
class PlantParams:
    """
    The simulated Pioneer 3; the defaults are the default profile, ``config/pioneer3.yaml``.

    Every field is documented, with its reasoning, in that file; the ranges are what the
    simulator accepts (physically meaningful, finite).
    """

    joints: tuple[str, ...] = param(('right_wheel_joint', 'left_wheel_joint'), 'string_array',
                                    'JointState names of the wheels (right, left).',
                                    read_only=True)
    wheel_radius: float = param(0.097, 'double', 'Wheel radius r_w (manufacturer: 0.097).',
                                lo=0.01, hi=1.0, unit='m', read_only=True)
    track_width: float = param(0.381, 'double', 'Robot width b between the wheels '
                               '(manufacturer: 0.381).', lo=0.05, hi=5.0, unit='m',
                               read_only=True)
    cm_offset: float = param(0.02, 'double', 'd: CM ahead of the axle midpoint, bare robot '
                             '(manufacturer: 0.02).', lo=-0.3, hi=0.3, unit='m')
    base_mass: float = param(9.0, 'double', 'Mass of the bare robot.', lo=0.1, hi=1000.0,
                             unit='kg')
    base_inertia: float = param(0.264, 'double', 'Yaw inertia of the bare robot about its CM.',
                                lo=1e-4, hi=1000.0, unit='kg m^2')
    wheel_inertia: float = param(0.012, 'double', 'I_w: wheel plus reflected motor inertia.',
                                 lo=1e-5, hi=10.0, unit='kg m^2')
    torque_limit_nm: float = param(3.0, 'double', 'Motor saturation: the largest wheel torque '
                                   'the drive delivers (P3-DX: 25 % grade with its 17 kg '
                                   'payload).', lo=1e-3, hi=1e4, unit='N m')
    viscous_friction: float = param(0.02, 'double', 'Viscous friction per wheel.', lo=0.0,
                                    hi=100.0, unit='N m s/rad')
    coulomb_friction: float = param(0.1, 'double', 'Coulomb (rolling) friction per wheel, bare '
                                    'robot.', lo=0.0, hi=100.0, unit='N m')
    stribeck_friction: float = param(0.007, 'double', 'Extra static friction at rest '
                                     '(Stribeck).', lo=0.0, hi=100.0, unit='N m')
    stribeck_velocity: float = param(0.1, 'double', 'Stribeck velocity.', lo=1e-4, hi=100.0,
                                     unit='rad/s')
    friction_smoothing_velocity: float = param(0.01, 'double', 'tanh width of Coulomb '
                                               'friction through zero.', lo=1e-5, hi=100.0,
                                               unit='rad/s')
    slip_ratio: float = param(0.005, 'double', 'Slip ratio at zero torque (<= slip_max).',
                              lo=0.0, hi=0.9)
    slip_per_nm: float = param(0.02, 'double', 'Slip ratio per N m of wheel torque.', lo=0.0,
                               hi=10.0, unit='1/(N m)')
    slip_max: float = param(0.2, 'double', 'Largest slip ratio.', lo=0.0, hi=0.9)
    disturbance_amplitude: tuple[float, float] = param(
        (0.007, 0.007), 'double_array', 'Amplitudes of d_s (right, left).', lo=-100.0,
        hi=100.0, size=2, unit='N m')
    disturbance_frequency: tuple[float, float] = param(
        (0.5, 0.3), 'double_array', 'Frequencies of d_s (right, left).', lo=0.0, hi=1000.0,
        size=2, unit='Hz')
    payload_mass: float = param(3.5, 'double', 'Periodic payload (paper: 3.5).', lo=0.0,
                                hi=1000.0, unit='kg')
    payload_inertia: float = param(0.03, 'double', 'Payload yaw inertia about its own CM.',
                                   lo=0.0, hi=1000.0, unit='kg m^2')
    payload_first_on: float = param(5.0, 'double', 'Time the payload is first put on.',
                                    lo=0.0, hi=1e6, unit='s')
    payload_on_time: float = param(5.0, 'double', 'Time the payload stays on (paper: 5).',
                                   lo=0.0, hi=1e6, unit='s')
    payload_off_time: float = param(5.0, 'double', 'Time the payload stays off (paper: 5).',
                                    lo=0.0, hi=1e6, unit='s')
    payload_positions: tuple[float, ...] = param(
        (0.10, -0.12, 0.0, 0.15, -0.05), 'double_array', 'Deck positions ahead of the axle, '
        'used in turn.', lo=-DECK_HALF_LENGTH, hi=DECK_HALF_LENGTH, unit='m')
    velocity_window: float = param(0.02, 'double', 'Encoder rates are count differences over '
                                   'the latest interval at least this long (one 20 ms period '
                                   'at 50 Hz).', lo=1e-4, hi=1.0, unit='s')
    encoder_ppr: int = param(500, 'integer', 'Encoder lines per motor revolution (paper: 500).',
                             lo=1, hi=1_000_000, read_only=True)
    encoder_quadrature: int = param(4, 'integer', 'Counted edges per line (quadrature: 4).',
                                    lo=1, hi=4, read_only=True)
    gear_ratio: float = param(38.3, 'double', 'Motor to wheel gear ratio.', lo=1e-3, hi=1e4,
                              read_only=True)
    integration_rate_hz: float = param(1000.0, 'double', 'Fixed integration rate, >= 1000.',
                                       lo=1000.0, hi=1e6, unit='Hz', read_only=True)
    velocity_coupling: bool = param(False, 'bool', 'The exact reduced dynamics: C_R(q_dot) '
                                    'q_dot, the terms in m d phi_dot of a CM off the axle '
                                    '(Fierro and Lewis), instead of the paper\'s C_R = 0 '
                                    '(the Python loop).', read_only=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        joint_names('joints', self.joints, 2)
        if self.slip_ratio > self.slip_max:
            raise ParameterError('slip_ratio', self.slip_ratio,
                                 f'must be <= slip_max = {self.slip_max:g}')
        payload_schedule(self.payload_mass, self.payload_on_time, self.payload_off_time)

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per wheel revolution."""
        return self.encoder_ppr * self.encoder_quadrature * self.gear_ratio

    @classmethod
    def from_values(cls, values: dict) -> 'PlantParams':
        """From a simulator's parameters (``pioneer3.base_mass`` ...), ignoring the others."""
        return from_values(cls, values, 'pioneer3')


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


def coupling(m: float, r: float, b: float, d: float) -> float:
    """``m d r^2 / b``: ``C_R(q_dot) = that phi_dot [[0, 1], [-1, 0]]`` (Fierro and Lewis)."""
    return m * d * r * r / b


def _friction(w: float, cv: float, fc: float, fs: float, inv_vs: float,
              inv_ve: float) -> float:
    """``f(w) = c_v w + (F_c + F_s exp(-(w / v_s)^2)) tanh(w / v_eps)`` [N m]."""
    coulomb = fc + fs * math.exp(-(w * inv_vs) ** 2)
    return cv * w + coulomb * math.tanh(w * inv_ve)


def _saturated_friction(w: float, cv: float, fc: float, fs: float, inv_vs: float,
                        inv_ve: float, sat: float) -> float:
    """Return ``c_v w +- F_c``: :func:`_wheel_friction` wherever ``|w| > sat``, by a select."""
    return cv * w + (fc if w > 0.0 else -fc)


def _wheel_friction(w: float, cv: float, fc: float, fs: float, inv_vs: float, inv_ve: float,
                    sat: float) -> float:
    """Return :func:`_friction` bit for bit, by :func:`_saturated_friction` beyond ``+-sat``."""
    if w > sat or w < -sat:
        return _saturated_friction(w, cv, fc, fs, inv_vs, inv_ve, sat)
    return _friction(w, cv, fc, fs, inv_vs, inv_ve)


def _accel(wr: float, wl: float, pr: float, pl: float, m11: float, m12: float, cv: float,
           fc: float, fs: float, inv_vs: float, inv_ve: float, sat: float,
           friction) -> tuple[float, float]:
    """
    Return ``w_dot = M_R^-1 (u - d_s - f(w))``, eq. (sys w2); see :meth:`Pioneer3._accel`.

    ``friction`` is :func:`_wheel_friction`, or :func:`_saturated_friction` where that holds.
    """
    fr = friction(wr, cv, fc, fs, inv_vs, inv_ve, sat)
    fl = friction(wl, cv, fc, fs, inv_vs, inv_ve, sat)
    dr, dl = pr - fr, pl - fl
    return m11 * dr + m12 * dl, m12 * dr + m11 * dl


def _substep(st, prm, friction, half_turn):
    """
    One substep of :func:`_integrate`: RK4 on the wheel rates, the ground truth's arc.

    ``st`` is ``(w_r, w_l, q_r, q_l, x, y, phi, pr1, pl1, s_r, c_r, s_l, c_l, c_phi,
    s_phi)``: the state, ``u - d_s`` at the substep's start, the disturbance's ``(sin, cos)``
    and the heading's ``(cos, sin)``; ``prm`` is ``(h, u_r, u_l, a_r, a_l, ds_r, dc_r, ds_l,
    dc_l, m11, m12, c_v, F_c, F_s, 1 / v_s, 1 / v_eps, sat, 1 - slip_r, 1 - slip_l, r,
    r / b)``. ``friction`` and ``half_turn`` are :func:`_wheel_friction` and
    :func:`_half_turn`, or their fast forms :func:`_saturated_friction` and
    :func:`_half_turn_series`, which give the same floats wherever the stages' smallest
    ``|w|`` is above ``sat`` and ``|half|`` below ``_SERIES_HALF``: it returns the new ``st``
    and those two.
    """
    wr, wl, qr, ql, x, y, phi, pr1, pl1, s_r, c_r, s_l, c_l, c_phi, s_phi = st
    h, u_r, u_l, a_r, a_l, ds_r, dc_r, ds_l, dc_l, m11, m12, cv, fc, fs, inv_vs, inv_ve, \
        sat, gr, gl, r, r_b = prm
    h2, h6 = 0.5 * h, h / 6.0
    # d_s at the substep's midpoint and end: (sin, cos) turned by om h / 2 twice
    s_r, c_r = s_r * dc_r + c_r * ds_r, c_r * dc_r - s_r * ds_r            # t + h / 2
    s_l, c_l = s_l * dc_l + c_l * ds_l, c_l * dc_l - s_l * ds_l
    pr2, pl2 = u_r - a_r * s_r, u_l - a_l * c_l
    s_r, c_r = s_r * dc_r + c_r * ds_r, c_r * dc_r - s_r * ds_r            # t + h
    s_l, c_l = s_l * dc_l + c_l * ds_l, c_l * dc_l - s_l * ds_l
    pr4, pl4 = u_r - a_r * s_r, u_l - a_l * c_l
    # classical RK4 on the wheel rates, eq. (sys w2)
    ar1, al1 = _accel(wr, wl, pr1, pl1, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, friction)
    wr2, wl2 = wr + h2 * ar1, wl + h2 * al1
    ar2, al2 = _accel(wr2, wl2, pr2, pl2, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, friction)
    wr3, wl3 = wr + h2 * ar2, wl + h2 * al2
    ar3, al3 = _accel(wr3, wl3, pr2, pl2, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, friction)
    wr4, wl4 = wr + h * ar3, wl + h * al3
    ar4, al4 = _accel(wr4, wl4, pr4, pl4, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, friction)
    dqr = h6 * (wr + 2.0 * (wr2 + wr3) + wr4)
    dql = h6 * (wl + 2.0 * (wl2 + wl3) + wl4)
    slowest = min(min(min(abs(wr), abs(wl)), min(abs(wr2), abs(wl2))),
                  min(min(abs(wr3), abs(wl3)), min(abs(wr4), abs(wl4))))
    wr += h6 * (ar1 + 2.0 * (ar2 + ar3) + ar4)
    wl += h6 * (al1 + 2.0 * (al2 + al3) + al4)
    # ground truth: the contact moves (1 - slip) of the wheel's turn, on an exact arc
    gqr, gql = gr * dqr, gl * dql
    dphi = r_b * (gqr - gql)
    half = 0.5 * dphi
    c_half, s_half, sinc = half_turn(half)
    chord = 0.5 * r * (gqr + gql) * sinc
    c_mid = c_phi * c_half - s_phi * s_half                 # cos(phi + half)
    s_mid = s_phi * c_half + c_phi * s_half                 # sin(phi + half)
    x += chord * c_mid
    y += chord * s_mid
    c_phi = c_mid * c_half - s_mid * s_half
    s_phi = s_mid * c_half + c_mid * s_half
    return (wr, wl, qr + dqr, ql + dql, x, y, phi + dphi, pr4, pl4, s_r, c_r, s_l, c_l, c_phi,
            s_phi), slowest, abs(half)


def _integrate(i0: int, i1: int, t0: float, h: float, wr: float, wl: float, qr: float,
               ql: float, x: float, y: float, phi: float, pr1: float, pl1: float, u_r: float,
               u_l: float, a_r: float, a_l: float, om_r: float, om_l: float, m11: float,
               m12: float, cv: float, fc: float, fs: float, inv_vs: float, inv_ve: float,
               sat: float, gr: float, gl: float, r: float, b: float):
    """
    Integrate substeps ``i0 .. i1 - 1`` of a step (``t = t0 + i h``), the mass unchanged.

    Classical RK4 on the wheel rates, eq. (sys w2), ``d_s`` at the stage times; the ground
    truth on exact arcs, the contact moving ``(1 - slip)`` of the wheel's turn
    (:func:`_substep`). ``pr1, pl1`` is ``u - d_s`` at the first substep's start; returns the
    state and it at the end. The plant's hot loop: compiled within :data:`HELD` (one
    source, see ``kernels``).
    """
    # d_s at the substeps' midpoints and ends, a_r sin(om_r t) and a_l cos(om_l t): (sin, cos)
    # of om t computed at the first substep's start and turned by om h / 2 for each half
    # substep (the angle-sum identities; within a few ulp of math.sin over a control period)
    h2 = 0.5 * h
    t1 = t0 + i0 * h
    s_r, c_r = math.sin(om_r * t1), math.cos(om_r * t1)
    s_l, c_l = math.sin(om_l * t1), math.cos(om_l * t1)
    ds_r, dc_r = math.sin(om_r * h2), math.cos(om_r * h2)
    ds_l, dc_l = math.sin(om_l * h2), math.cos(om_l * h2)
    # the heading's (cos, sin), turned with it along each arc
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    prm = (h, u_r, u_l, a_r, a_l, ds_r, dc_r, ds_l, dc_l, m11, m12, cv, fc, fs, inv_vs, inv_ve,
           sat, gr, gl, r, r / b)
    for _ in range(i0, i1):
        (wr, wl, qr, ql, x, y, phi, pr1, pl1, s_r, c_r, s_l, c_l, c_phi, s_phi), _, _ = \
            _substep((wr, wl, qr, ql, x, y, phi, pr1, pl1, s_r, c_r, s_l, c_l, c_phi, s_phi),
                     prm, _wheel_friction, _half_turn)
    return wr, wl, qr, ql, x, y, phi, pr1, pl1


#: the entries of a plant's packed parameters (:meth:`Pioneer3.packed`, a row per plant)
(P_A_R, P_A_L, P_OM_R, P_OM_L, P_CV, P_FS, P_INV_VS, P_INV_VE, P_R, P_B, P_D, P_LIM,
 P_SLIP_RATIO, P_SLIP_PER_NM, P_SLIP_MAX, P_PER_RAD, P_WINDOW, N_PLANT) = range(18)
#: the rows of a payload schedule (:meth:`Pioneer3._schedule`, ``[plant, row, state]``): the
#: time the state ends (the next change; inf for the last), its ``M_R^-1``, Coulomb friction,
#: friction's saturation speed, ``C_R``'s factor, mass, whether the payload is on, where
(S_END, S_M11, S_M12, S_FC, S_SAT, S_CRB, S_MASS, S_ON, S_PX, N_SCHED) = range(10)


def _record_signals(row, c, qr, ql, wr, wl, x, y, phi, d, c_phi, s_phi, on, px, mass, slip_r,
                    slip_l):
    """Write :attr:`Pioneer3.SIGNALS` into ``row`` from column ``c`` on, in their order."""
    row[c] = qr
    row[c + 1] = ql
    row[c + 2] = wr
    row[c + 3] = wl
    row[c + 4] = x + d * c_phi                      # the point cm_offset ahead of the axle
    row[c + 5] = y + d * s_phi
    row[c + 6] = phi
    row[c + 7] = on
    row[c + 8] = px
    row[c + 9] = mass
    row[c + 10] = slip_r
    row[c + 11] = slip_l


def _hold(tau_r, tau_l, prm, ln):
    """
    Return the wheel torques the motors hold, ``(u_r, u_l, saturated, slip_r, slip_l)``.

    A torque beyond ``torque_limit_nm`` is clipped to it; the slip ratio is the held
    torque's. ``prm[ln]`` is the plant's packed parameters.
    """
    lim = prm[ln, P_LIM]
    saturated = abs(tau_r) > lim or abs(tau_l) > lim
    u_r, u_l = tau_r, tau_l
    if saturated:                                   # the motors saturate
        u_r, u_l = min(max(u_r, -lim), lim), min(max(u_l, -lim), lim)
    slip_r = min(prm[ln, P_SLIP_RATIO] + prm[ln, P_SLIP_PER_NM] * abs(u_r), prm[ln, P_SLIP_MAX])
    slip_l = min(prm[ln, P_SLIP_RATIO] + prm[ln, P_SLIP_PER_NM] * abs(u_l), prm[ln, P_SLIP_MAX])
    return u_r, u_l, saturated, slip_r, slip_l


def _held_period(t0, dt, n_sub, h, wr, wl, qr, ql, x, y, phi, u_r, u_l, gr, gl, prm, sched, ln,
                 jj, coupled):
    """
    Integrate one step of ``dt`` = ``n_sub`` substeps of ``h`` with ``u`` held from ``t0``.

    The payload's state is ``sched[ln, :, jj]``; a change due at a substep's start applies
    to that substep, one due at the step's end from then on. Returns the state and the
    payload state's index at the end (:meth:`Pioneer3.step`, and the compiled loop's).
    """
    a_r, a_l = prm[ln, P_A_R], prm[ln, P_A_L]
    om_r, om_l = prm[ln, P_OM_R], prm[ln, P_OM_L]
    cv, fs, inv_vs, inv_ve = prm[ln, P_CV], prm[ln, P_FS], prm[ln, P_INV_VS], prm[ln, P_INV_VE]
    r, b = prm[ln, P_R], prm[ln, P_B]
    # drive minus disturbance, u - d_s(t), at the step's start (then carried on)
    pr1, pl1 = u_r - a_r * math.sin(om_r * t0), u_l - a_l * math.cos(om_l * t0)
    i = 0
    while i < n_sub:
        # the substeps before the next payload change
        k = n_sub
        if t0 + (n_sub - 1) * h >= sched[ln, S_END, jj] - 1e-9:
            k = i
            while t0 + k * h < sched[ln, S_END, jj] - 1e-9:
                k += 1
        m11, m12 = sched[ln, S_M11, jj], sched[ln, S_M12, jj]
        fc, sat = sched[ln, S_FC, jj], sched[ln, S_SAT, jj]
        if k > i and coupled:                       # the exact reduced model
            wr, wl, qr, ql, x, y, phi = _integrate_coupled(
                i, k, t0, h, wr, wl, qr, ql, x, y, phi, u_r, u_l, a_r, a_l, om_r, om_l, m11,
                m12, cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b, sched[ln, S_CRB, jj])
        elif k > i:
            wr, wl, qr, ql, x, y, phi, pr1, pl1 = _integrate(
                i, k, t0, h, wr, wl, qr, ql, x, y, phi, pr1, pl1, u_r, u_l, a_r, a_l, om_r,
                om_l, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b)
        if k < n_sub:
            while t0 + k * h >= sched[ln, S_END, jj] - 1e-9:
                jj += 1
        i = k
    t = t0 + dt
    while t >= sched[ln, S_END, jj] - 1e-9:         # a change due now shows from now on
        jj += 1
    return wr, wl, qr, ql, x, y, phi, jj


def _accel_coupled(wr, wl, pr, pl, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat, c_rb, r_b):
    """``w_dot = M_R^-1 (u - d_s - f(w) - C_R(w) w)``: eq. (sys w2) with eq. (sys w4)'s C_R."""
    dphi = r_b * (wr - wl)                                 # phi_dot, eq. (S)
    # C_R(q_dot) q_dot = m d r^2 / b phi_dot [w_l, -w_r] (Fierro and Lewis; C_R = 0 at d = 0)
    return _accel(wr, wl, pr - c_rb * dphi * wl, pl + c_rb * dphi * wr, m11, m12, cv, fc, fs,
                  inv_vs, inv_ve, sat, _wheel_friction)


def _integrate_coupled(i0: int, i1: int, t0: float, h: float, wr: float, wl: float, qr: float,
                       ql: float, x: float, y: float, phi: float, u_r: float, u_l: float,
                       a_r: float, a_l: float, om_r: float, om_l: float, m11: float,
                       m12: float, cv: float, fc: float, fs: float, inv_vs: float,
                       inv_ve: float, sat: float, gr: float, gl: float, r: float, b: float,
                       c_rb: float):
    """
    :func:`_integrate` with the exact reduced dynamics (``velocity_coupling``).

    Classical RK4 on the wheel rates with ``C_R(q_dot) q_dot`` (:func:`_accel_coupled`), ``d_s``
    at the stage times; the ground truth on exact arcs as :func:`_integrate`'s.
    """
    r_b = r / b
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    h2, h6 = 0.5 * h, h / 6.0
    for i in range(i0, i1):
        t = t0 + i * h
        pr1, pl1 = u_r - a_r * math.sin(om_r * t), u_l - a_l * math.cos(om_l * t)
        pr2, pl2 = u_r - a_r * math.sin(om_r * (t + h2)), u_l - a_l * math.cos(om_l * (t + h2))
        pr4, pl4 = u_r - a_r * math.sin(om_r * (t + h)), u_l - a_l * math.cos(om_l * (t + h))
        ar1, al1 = _accel_coupled(wr, wl, pr1, pl1, m11, m12, cv, fc, fs, inv_vs, inv_ve, sat,
                                  c_rb, r_b)
        wr2, wl2 = wr + h2 * ar1, wl + h2 * al1
        ar2, al2 = _accel_coupled(wr2, wl2, pr2, pl2, m11, m12, cv, fc, fs, inv_vs, inv_ve,
                                  sat, c_rb, r_b)
        wr3, wl3 = wr + h2 * ar2, wl + h2 * al2
        ar3, al3 = _accel_coupled(wr3, wl3, pr2, pl2, m11, m12, cv, fc, fs, inv_vs, inv_ve,
                                  sat, c_rb, r_b)
        wr4, wl4 = wr + h * ar3, wl + h * al3
        ar4, al4 = _accel_coupled(wr4, wl4, pr4, pl4, m11, m12, cv, fc, fs, inv_vs, inv_ve,
                                  sat, c_rb, r_b)
        dqr = h6 * (wr + 2.0 * (wr2 + wr3) + wr4)
        dql = h6 * (wl + 2.0 * (wl2 + wl3) + wl4)
        wr += h6 * (ar1 + 2.0 * (ar2 + ar3) + ar4)
        wl += h6 * (al1 + 2.0 * (al2 + al3) + al4)
        gqr, gql = gr * dqr, gl * dql                      # the contact: (1 - slip) of it
        dphi = r_b * (gqr - gql)
        c_half, s_half, sinc = _half_turn(0.5 * dphi)
        chord = 0.5 * r * (gqr + gql) * sinc
        c_mid = c_phi * c_half - s_phi * s_half
        s_mid = s_phi * c_half + c_phi * s_half
        x += chord * c_mid
        y += chord * s_mid
        c_phi = c_mid * c_half - s_mid * s_half
        s_phi = s_mid * c_half + c_mid * s_half
        qr, ql, phi = qr + dqr, ql + dql, phi + dphi
    return wr, wl, qr, ql, x, y, phi


#: the plant's step, compiled with numba when it is there (see :mod:`asrc_ros.core.kernels.kernel`)
HELD = Kernel(_held_period, helpers=(_friction, _saturated_friction, _wheel_friction, _accel,
                                     _half_turn_series, _half_turn, _substep, _integrate,
                                     _accel_coupled, _integrate_coupled),
              outline=(_integrate, _integrate_coupled),     # 31 arguments
              warm=(0.0, 0.02, 20, 0.001, *(0.0,) * 9, 1.0, 1.0, np.zeros((1, N_PLANT)),
                    np.full((1, N_SCHED, 1), math.inf), 0, 0, False))


class Pioneer3:
    """
    The simulated robot: wheel dynamics, slip, payload schedule, encoders, ground-truth pose.

    A :class:`~asrc_ros.core.plants.base.Plant`: ``kind``, ``joints``, ``labels`` (the signals'
    suffixes), ``measure()``, ``step(tau, dt)``, ``SIGNALS`` and ``signals()``.

    Parameters
    ----------
    params : PlantParams
        The plant profile.
    pose0 : Pose
        Initial pose of the axle midpoint.

    """

    kind = 'pioneer3'
    MOBILE = True                    # a mobile base (plants.MobileBase)
    LEGACY_NAMES = True              # asrc_ros 0.1's flat names (payload_mass ...) are read
    METRIC = 'rms_ep_m'              # the paper's E_p
    labels = ('r', 'l')
    #: the plant's own signals, recorded beside the controller's
    SIGNALS = ('q_true_r', 'q_true_l', 'q_dot_true_r', 'q_dot_true_l', 'x_truth', 'y_truth',
               'phi_truth', 'payload_on', 'payload_x', 'mass', 'slip_r', 'slip_l')

    def __init__(self, params: PlantParams | None = None,
                 pose0: Pose = Pose(0.0, 0.0, 0.0)) -> None:
        self.params = params if params is not None else PlantParams()
        self._pose0 = pose0
        self._held = HELD.ready()               # compiled (or loaded) now, not mid-run
        self.reset()

    @property
    def joints(self) -> tuple[str, ...]:
        """The JointState names of the wheels."""
        return self.params.joints

    wheel_radius = property(lambda self: self.params.wheel_radius, doc='r_w [m].')
    track_width = property(lambda self: self.params.track_width, doc='b [m].')
    cm_offset = property(lambda self: self.params.cm_offset, doc='d [m], bare robot.')

    def signals(self) -> list[float]:
        """Return the values of :data:`SIGNALS` now (the slip: of the last step)."""
        px = self.payload_x
        row = [0.0] * len(self.SIGNALS)
        _record_signals(row, 0, self.q[0], self.q[1], self.w[0], self.w[1], self.x, self.y,
                        self.phi, self.params.cm_offset, math.cos(self.phi), math.sin(self.phi),
                        float(self.payload_on), px if px is not None else math.nan,
                        self.mass.m, self.slip[0], self.slip[1])
        return row

    def payload(self) -> tuple[bool, float, float]:
        """``(on, mass [kg], deck position [m] or NaN)``."""
        x = self.payload_x
        return self.payload_on, self.mass.m - self.params.base_mass, \
            x if x is not None else math.nan

    def set_params(self, params: PlantParams) -> None:
        """
        Take a new profile from now on, keeping the state (time, wheels, pose, payload).

        The encoder and the integration rate cannot change while running.
        """
        for name in ('encoder_ppr', 'encoder_quadrature', 'gear_ratio', 'integration_rate_hz',
                     'joints'):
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
        self._packed = self.packed()

    def packed(self) -> np.ndarray:
        """Return the parameters the step's kernels read, one row (named by ``P_*``)."""
        p = self.params
        row = np.zeros((1, N_PLANT))
        row[0, P_A_R], row[0, P_A_L] = p.disturbance_amplitude
        row[0, P_OM_R] = 2.0 * math.pi * p.disturbance_frequency[0]
        row[0, P_OM_L] = 2.0 * math.pi * p.disturbance_frequency[1]
        row[0, P_CV], row[0, P_FS] = p.viscous_friction, p.stribeck_friction
        row[0, P_INV_VS] = 1.0 / p.stribeck_velocity
        row[0, P_INV_VE] = 1.0 / p.friction_smoothing_velocity
        row[0, P_R], row[0, P_B], row[0, P_D] = p.wheel_radius, p.track_width, p.cm_offset
        row[0, P_LIM] = p.torque_limit_nm
        row[0, P_SLIP_RATIO], row[0, P_SLIP_PER_NM] = p.slip_ratio, p.slip_per_nm
        row[0, P_SLIP_MAX] = p.slip_max
        row[0, P_PER_RAD] = p.counts_per_rev / (2.0 * math.pi)
        row[0, P_WINDOW] = p.velocity_window
        return row

    def reset(self) -> None:
        """Back to rest at ``t = 0``, wheels at 0, no payload."""
        p = self.params
        self.t = 0.0
        self.q = [0.0, 0.0]          # true wheel angles [rad]
        self.w = [0.0, 0.0]          # true wheel rates [rad/s]
        self.x, self.y, self.phi = self._pose0   # ground truth, axle midpoint
        self.tau_applied = [0.0, 0.0]
        self.slip = [0.0, 0.0]
        self.saturated = False       # the last step's command was beyond torque_limit_nm
        self.saturated_steps = 0
        self.faults = 0              # steps that would have left the state not finite
        self.encoders = Encoders(p.counts_per_rev, p.velocity_window)
        self._derive()
        self._payload_index = -1     # how many times the payload has been put on, minus one
        self._payload_on = False
        self._set_mass(None)
        self._next_switch = p.payload_first_on if p.payload_mass > 0.0 else math.inf

    def start_at(self, t: float, q: Sequence[float], w: Sequence[float],
                 pose: Pose = Pose(0.0, 0.0, 0.0)) -> None:
        """
        Restart as a model of the robot measured at time ``t``: what a prediction starts from.

        The wheels where the encoders read ``q`` (in the middle of those counts), turning at
        ``w``, the axle midpoint at ``pose``; the payload where its schedule has it at ``t``;
        the encoders read now, so the next reading's rate is over the interval from ``t``.
        """
        self.reset()
        self._schedule(t)                          # every switch due by t
        self.t = float(t)
        per = self.encoders.per_rad
        self.q = [(math.floor(x * per + 1e-6) + 0.5) / per for x in q]
        self.w = [float(x) for x in w]
        self.x, self.y, self.phi = (float(v) for v in pose)
        self.measure()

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
        self._c_rb = coupling(self.mass.m, p.wheel_radius, p.track_width, self.mass.d)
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

    def _schedule(self, until: float) -> np.ndarray:
        """
        Switch the payload through every change due by ``until``; return the states passed.

        The schedule of :func:`_held_period` (one plant, rows ``S_*``): the state now, then
        each state a change starts, the last one lasting for ever.
        """
        states = [self._payload_state()]
        while until >= self._next_switch - 1e-9:
            states[-1][S_END] = self._next_switch
            self._switch_payload()
            states.append(self._payload_state())
        # C-contiguous, as the kernel was compiled for: a transposed view is another type to
        # numba (a compile mid-run, at the first switch) and no type of the built twin
        return np.ascontiguousarray(np.array(states).T.reshape(1, N_SCHED, len(states)))

    def schedule_ahead(self, until: float) -> np.ndarray:
        """Return :meth:`_schedule`'s states from now to ``until``, the plant unchanged."""
        keep = (self._payload_index, self._payload_on, self._next_switch, self.mass)
        sched = self._schedule(until)
        self._payload_index, self._payload_on, self._next_switch, _ = keep
        self._set_mass(self.payload_x)
        return sched

    def _payload_state(self) -> list[float]:
        """Return the payload state's entries of a schedule (rows ``S_*``), lasting for ever."""
        px = self.payload_x
        state = [0.0] * N_SCHED
        state[S_END], state[S_M11], state[S_M12] = math.inf, self._minv[0], self._minv[1]
        state[S_FC], state[S_SAT], state[S_CRB] = self._coulomb, self._w_sat, self._c_rb
        state[S_MASS], state[S_ON] = self.mass.m, float(self.payload_on)
        state[S_PX] = math.nan if px is None else px
        return state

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
        return self.encoders.counts(self.q)

    def measure(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """
        Read the encoders: angles and rates at the current time.

        See :class:`~asrc_ros.core.plants.encoders.Encoders`: the rates are the count differences
        over the latest ``velocity_window``, as the robot's firmware reports them; read once per 20
        ms period, those of the last period.
        """
        self.encoders.window = self.params.velocity_window      # a live parameter
        return self.encoders.read(self.t, self.q)

    def friction(self, w: float) -> float:
        """
        Friction torque [N m] of one wheel at rate ``w`` with the current payload.

        ``f(w) = c_v w + (F_c + F_s exp(-(w / v_s)^2)) tanh(w / v_eps)``, the Coulomb part
        ``F_c`` scaled by the robot's weight.
        """
        return _friction(w, self._cv, self._coulomb, self._fs, self._inv_vs, self._inv_ve)

    def _accel(self, wr: float, wl: float, pr: float, pl: float) -> tuple[float, float]:
        """Return the wheels' accelerations ``w_dot = M_R^-1 (u - d_s - f(w))``.

        Eq. (sys w2), with ``pr, pl`` the drive minus the disturbance, ``u - d_s``. ``f`` is
        :meth:`friction`, bit for bit (a test checks it), by its fast path: beyond ``+-_w_sat``
        it is exactly ``c_v w +- F_c`` in IEEE doubles (see :meth:`_set_mass`), so the
        exponential and the tanh are skipped there (the plant's hot path: 80 calls a period).
        """
        return _accel(wr, wl, pr, pl, *self._minv, self._cv, self._coulomb, self._fs,
                      self._inv_vs, self._inv_ve, self._w_sat, _wheel_friction)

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
        Hold the wheel torques ``tau`` [N m] for ``dt`` seconds and integrate.

        A wheel torque beyond ``torque_limit_nm`` is clipped to it (the motors saturate;
        ``saturated``, ``saturated_steps``). ``dt`` is split into the fewest equal steps not
        longer than ``1 / integration_rate_hz``; each is one classical Runge-Kutta step of
        eq. (sys w2), ``d_s`` evaluated at the stage times.

        Raises
        ------
        InputError
            ``tau`` or ``dt`` not finite (nothing changes).
        PlantFault
            The step would have left a state that is not finite; the plant stays where the
            step started with its wheels stopped (time and payload schedule advance).

        """
        tau_r, tau_l = float(tau[0]), float(tau[1])
        if not (math.isfinite(tau_r) and math.isfinite(tau_l)):
            raise InputError(f'tau = {list(tau)}: every entry must be finite')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f'dt = {dt!r}: must be a finite number > 0')
        p = self.params
        n_sub = max(1, math.ceil(dt / self._step - 1e-9))
        u_r, u_l, saturated, slip_r, slip_l = _hold(tau_r, tau_l, self._packed, 0)
        self.saturated = bool(saturated)
        if self.saturated:
            self.saturated_steps += 1
        u_r, u_l = float(u_r), float(u_l)                  # wheel torques [N m]
        self.tau_applied = [u_r, u_l]
        self.slip = [float(slip_r), float(slip_l)]
        t0 = self.t
        self.t = t0 + dt
        # the payload's states over the step (the plant's own switches, all due by its end)
        sched = self._schedule(self.t)
        wr, wl, qr, ql, x, y, phi, _ = self._held(
            t0, dt, n_sub, dt / n_sub, *self.w, *self.q, self.x, self.y, self.phi, u_r, u_l,
            1.0 - slip_r, 1.0 - slip_l, self._packed, sched, 0, 0, p.velocity_coupling)
        if not all(map(math.isfinite, (qr, ql, wr, wl, x, y, phi))):
            # never keep (or publish) a state that is not finite: stay where the step started,
            # wheels stopped, and say so
            self.w = [0.0, 0.0]
            self.tau_applied = [0.0, 0.0]
            self.faults += 1
            raise PlantFault(f'the step to t = {self.t:.3f} s gave a state that is not finite '
                             f'(q = {[qr, ql]}, w = {[wr, wl]}); the wheels are stopped where '
                             'they were')
        self.q = [float(qr), float(ql)]
        self.w = [float(wr), float(wl)]
        self.x, self.y, self.phi = float(x), float(y), float(phi)
