"""
A planar two-link arm in the vertical plane: an Euler-Lagrange plant with C(q, q_dot) != 0.

The paper's theory (Section II) is for any EL system, eq. (sys)::

    M(q) q_ddot + C(q, q_dot) q_dot + g(q) + f(q_dot) + d_s = tau

and this plant has every term: with ``q_1`` the shoulder angle from the downward vertical and
``q_2`` the elbow angle relative to link 1 (the convention of Kelly, Santibanez and Loria,
*Control of Robot Manipulators in Joint Space*, Springer 2005, ch. 5, whose Pelican prototype
gives the default parameters, ``config/arm2.yaml``)::

    M(q) = [[th1 + 2 th2 c2, th3 + th2 c2], [th3 + th2 c2, th3]]
    C(q, q_dot) = [[-th2 s2 q_dot_2, -th2 s2 (q_dot_1 + q_dot_2)], [th2 s2 q_dot_1, 0]]
    g(q) = [(m1 lc1 + m2 l1) g0 s1 + m2 lc2 g0 s12, m2 lc2 g0 s12]
    th1 = m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2,  th2 = m2 l1 lc2,  th3 = m2 lc2^2 + I2

``f`` is viscous plus Coulomb friction per joint (smooth through zero), ``d_s`` a bounded
disturbance. A payload of ``payload_mass`` is held at the tip (distance ``l2`` along link 2)
for ``payload_on_time``, released for ``payload_off_time``, and so on: it changes link 2's
mass, centre and inertia, so ``M``, ``C`` and ``g``. The motors saturate at
``torque_limit_nm`` per joint. Joint encoders of ``encoder_counts`` counts per turn; rates
from count differences over ``velocity_window``, as for the Pioneer. Classical RK4 at a fixed
``integration_rate_hz`` (at least 1 kHz) with the command held over each control period
(zero-order hold).

``M - 2C`` terms: ``M_dot - 2C`` is skew-symmetric (Property 1), ``M`` is uniformly positive
definite (Property 3); the tests check both, energy conservation without friction and input,
and the equations against Lagrange's equations evaluated numerically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from ..params.checks import from_values, joint_names, param, payload_schedule, validate_fields
from ..params.errors import InputError, ParameterError
from .base import Plant, PlantFault, Regressor, register
from .encoders import EncodedJoints, Encoders
from .urdf import document, planar_arm

__all__ = ['Arm2Params', 'Arm2', 'inertia_parameters', 'tip_of', 'arm2_regressor', 'REGRESSOR']

G0 = 9.81


@dataclass(frozen=True)
class Arm2Params:
    """The simulated two-link arm; defaults: the Pelican prototype (``config/arm2.yaml``)."""

    joints: tuple[str, ...] = param(('shoulder_joint', 'elbow_joint'), 'string_array',
                                    'JointState names of the joints.', read_only=True)
    link_lengths: tuple[float, float] = param((0.26, 0.26), 'double_array',
                                              'l1, l2: link lengths.', lo=0.01, hi=5.0, size=2,
                                              unit='m', read_only=True)
    link_masses: tuple[float, float] = param((6.5225, 2.0458), 'double_array', 'm1, m2.',
                                             lo=0.01, hi=1000.0, size=2, unit='kg')
    com_distances: tuple[float, float] = param((0.0983, 0.0229), 'double_array',
                                               'lc1, lc2: from each joint to its link\'s '
                                               'centre of mass.', lo=0.0, hi=5.0, size=2,
                                               unit='m')
    link_inertias: tuple[float, float] = param((0.1213, 0.0116), 'double_array',
                                               'I1, I2: about each link\'s centre of mass.',
                                               lo=1e-6, hi=100.0, size=2, unit='kg m^2')
    viscous_friction: tuple[float, float] = param((2.288, 0.175), 'double_array',
                                                  'Viscous friction per joint.', lo=0.0,
                                                  hi=100.0, size=2, unit='N m s/rad')
    coulomb_friction: tuple[float, float] = param((7.17, 1.734), 'double_array',
                                                  'Coulomb friction per joint.', lo=0.0,
                                                  hi=100.0, size=2, unit='N m')
    friction_smoothing_velocity: float = param(0.01, 'double', 'tanh width of Coulomb '
                                               'friction through zero.', lo=1e-5, hi=10.0,
                                               unit='rad/s')
    torque_limit_nm: tuple[float, float] = param((150.0, 15.0), 'double_array',
                                                 'Motor saturation per joint.', lo=1e-3,
                                                 hi=1e4, size=2, unit='N m')
    disturbance_amplitude: tuple[float, float] = param((0.5, 0.1), 'double_array',
                                                       'Amplitudes of d_s per joint.',
                                                       lo=-100.0, hi=100.0, size=2,
                                                       unit='N m')
    disturbance_frequency: tuple[float, float] = param((0.5, 0.3), 'double_array',
                                                       'Frequencies of d_s per joint.',
                                                       lo=0.0, hi=1000.0, size=2, unit='Hz')
    payload_mass: float = param(0.5, 'double', 'Payload held at the tip.', lo=0.0,
                                hi=100.0, unit='kg')
    payload_first_on: float = param(5.0, 'double', 'Time the payload is first picked.',
                                    lo=0.0, hi=1e6, unit='s')
    payload_on_time: float = param(5.0, 'double', 'Time the payload is held.', lo=0.0,
                                   hi=1e6, unit='s')
    payload_off_time: float = param(5.0, 'double', 'Time the payload is put down.', lo=0.0,
                                    hi=1e6, unit='s')
    encoder_counts: int = param(262144, 'integer', 'Encoder counts per joint turn (an 18-bit '
                                'absolute joint encoder; assumed).', lo=4, hi=1 << 30,
                                read_only=True)
    velocity_window: float = param(0.001, 'double', 'Rates are count differences over the '
                                   'latest interval at least this long (one 1 ms period at '
                                   '1 kHz).', lo=1e-4, hi=1.0, unit='s')
    integration_rate_hz: float = param(4000.0, 'double', 'Fixed integration rate, >= 1000.',
                                       lo=1000.0, hi=1e6, unit='Hz', read_only=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        joint_names('joints', self.joints, 2)
        l1, l2 = self.link_lengths
        for i, (lc, length) in enumerate(zip(self.com_distances, (l1, l2))):
            if lc > length:
                raise ParameterError('com_distances', list(self.com_distances),
                                     f'entry {i} must be <= its link length {length:g}')
        payload_schedule(self.payload_mass, self.payload_on_time, self.payload_off_time)

    @classmethod
    def from_values(cls, values: dict) -> 'Arm2Params':
        """From a simulator's parameters (``arm2.link_masses`` ...), ignoring the others."""
        return from_values(cls, values, 'arm2')


def inertia_parameters(p: Arm2Params, payload: bool) -> tuple[float, float, float, float, float]:
    """``(th1, th2, th3, k1, k2)``.

    The inertia parameters of ``M(q)`` and the gravity coefficients ``g(q) = [k1 s1 + k2 s12, k2
    s12]``, with or without the payload.
    """
    (m1, m2), (l1, l2) = p.link_masses, p.link_lengths
    (lc1, lc2), (i1, i2) = p.com_distances, p.link_inertias
    if payload and p.payload_mass > 0.0:
        mp = p.payload_mass                              # a point mass at the tip
        lc2_new = (m2 * lc2 + mp * l2) / (m2 + mp)
        i2 = i2 + m2 * (lc2 - lc2_new) ** 2 + mp * (l2 - lc2_new) ** 2
        m2, lc2 = m2 + mp, lc2_new
    th1 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2) + i1 + i2
    th2 = m2 * l1 * lc2
    th3 = m2 * lc2 * lc2 + i2
    return th1, th2, th3, (m1 * lc1 + m2 * l1) * G0, m2 * lc2 * G0


def tip_of(link_lengths: Sequence[float], q: Sequence[float]) -> tuple[float, float]:
    """Return the tip's ``(x, y)`` [m] at joint angles ``q``: the shoulder at the origin, y up."""
    (l1, l2), (q1, q2) = link_lengths, q
    return (l1 * math.sin(q1) + l2 * math.sin(q1 + q2),
            -l1 * math.cos(q1) - l2 * math.cos(q1 + q2))


def arm2_regressor(q, w, v, a, v_c, Y):
    """
    Write the arm's regressor ``Y`` (rows of ``Y``): its dynamics linear in ``theta``.

    ``theta = [th1, th2, th3, k1, k2, f_v1, f_v2, f_c1, f_c2]`` (:func:`inertia_parameters`'
    and the friction's; Spong, Hutchinson, Vidyasagar, *Robot Modeling and Control*, ch. 9),
    ``sg_i = tanh(w_i / v_c)``::

        Y_1 = [a_1, c2 (2 a_1 + a_2) - s2 (w_2 v_1 + (w_1 + w_2) v_2), a_2, s1, s12, w_1, 0,
               sg_1, 0]
        Y_2 = [0, c2 a_1 + s2 w_1 v_1, a_1 + a_2, 0, s12, 0, w_2, 0, sg_2]
    """
    sg1 = math.tanh(w[0] / v_c)
    sg2 = math.tanh(w[1] / v_c)
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    row = Y[0]
    row[0] = a[0]
    row[1] = c2 * (2.0 * a[0] + a[1]) - s2 * (w[1] * v[0] + (w[0] + w[1]) * v[1])
    row[2], row[3], row[4] = a[1], s1, s12
    row[5], row[6], row[7], row[8] = w[0], 0.0, sg1, 0.0
    row = Y[1]
    row[0] = 0.0
    row[1] = c2 * a[0] + s2 * w[0] * v[0]
    row[2], row[3], row[4] = a[0] + a[1], 0.0, s12
    row[5], row[6], row[7], row[8] = 0.0, w[1], 0.0, sg2


#: the arm's regressor (``slotine_li.regressor: arm2``)
REGRESSOR = Regressor('arm2', ('th1', 'th2', 'th3', 'k1', 'k2', 'f_v1', 'f_v2', 'f_c1', 'f_c2'),
                      2, arm2_regressor)


@register
class Arm2(EncodedJoints, Plant):
    """The simulated arm: dynamics, payload schedule, encoders, motor limits (see above)."""

    kind = 'arm2'
    params_type = Arm2Params
    LEGACY_NAMES = False             # no flat names of asrc_ros 0.1
    labels = ('1', '2')
    REGRESSOR = REGRESSOR
    #: the plant's own signals, recorded beside the controller's
    SIGNALS = ('q_true_1', 'q_true_2', 'q_dot_true_1', 'q_dot_true_2', 'x_tip', 'y_tip',
               'payload_on', 'payload_mass')

    def __init__(self, params: Arm2Params | None = None) -> None:
        self.params = params if params is not None else Arm2Params()
        self.reset()

    @classmethod
    def urdf(cls, params: Arm2Params, mujoco: bool = False) -> str:
        """Return the arm's URDF: ``link_1``, ``link_2``, ``tip`` (:func:`arm2_mjcf`'s)."""
        return document(planar_arm(cls.kind, params.joints, params.link_lengths,
                                   params.link_masses, params.com_distances,
                                   params.link_inertias), mujoco)

    @property
    def joints(self) -> tuple[str, ...]:
        """The JointState names of the joints."""
        return self.params.joints

    def reset(self) -> None:
        """At rest, hanging down (q = 0), at t = 0, no payload."""
        p = self.params
        self.t = 0.0
        self.q = [0.0, 0.0]
        self.w = [0.0, 0.0]
        self.tau_applied = [0.0, 0.0]
        self.saturated = False
        self.saturated_steps = 0
        self.faults = 0
        self.encoders = Encoders(p.encoder_counts, p.velocity_window)
        self.payload_on = False
        self._next_switch = p.payload_first_on if p.payload_mass > 0.0 else math.inf
        self._set_inertia()

    def start_at(self, t: float, q: Sequence[float], w: Sequence[float]) -> None:
        """
        Restart as a model of the arm measured at time ``t``: what a prediction starts from.

        The joints where the encoders read ``q`` (in the middle of those counts), moving at
        ``w``; the payload where its schedule has it at ``t``; the encoders read now.
        """
        self.reset()
        while t >= self._next_switch - 1e-9:
            self._switch_payload()
        self.t = float(t)
        per = self.encoders.per_rad
        self.q = [(math.floor(x * per + 1e-6) + 0.5) / per for x in q]
        self.w = [float(x) for x in w]
        self.measure()

    def set_params(self, params: Arm2Params) -> None:
        """Take a new profile from now on, keeping the state.

        The geometry and encoders stay fixed.
        """
        for name in ('link_lengths', 'encoder_counts', 'integration_rate_hz', 'joints'):
            if getattr(params, name) != getattr(self.params, name):
                raise ParameterError(name, getattr(params, name), 'cannot change while running')
        self.params = params
        self._set_inertia()

    def _set_inertia(self) -> None:
        self._th = inertia_parameters(self.params, self.payload_on)

    # -- model ----------------------------------------------------------------------------

    def mass_matrix(self, q: Sequence[float]) -> tuple[tuple[float, float], tuple[float, float]]:
        """``M(q)``."""
        th1, th2, th3, _, _ = self._th
        c2 = math.cos(q[1])
        m12 = th3 + th2 * c2
        return (th1 + 2.0 * th2 * c2, m12), (m12, th3)

    def coriolis(self, q: Sequence[float], w: Sequence[float]):
        """``C(q, q_dot)``."""
        th2 = self._th[1]
        h = th2 * math.sin(q[1])
        return (-h * w[1], -h * (w[0] + w[1])), (h * w[0], 0.0)

    def gravity(self, q: Sequence[float]) -> tuple[float, float]:
        """``g(q)``."""
        _, _, _, k1, k2 = self._th
        s12 = math.sin(q[0] + q[1])
        return k1 * math.sin(q[0]) + k2 * s12, k2 * s12

    def friction(self, w: Sequence[float]) -> tuple[float, float]:
        """``f(q_dot)``: viscous plus smooth Coulomb per joint."""
        p = self.params
        ve = p.friction_smoothing_velocity
        return tuple(fv * x + fc * math.tanh(x / ve)
                     for fv, fc, x in zip(p.viscous_friction, p.coulomb_friction, w))

    def disturbance(self, t: float) -> tuple[float, float]:
        """``d_s(t)`` [N m]."""
        (a1, a2), (f1, f2) = self.params.disturbance_amplitude, \
            self.params.disturbance_frequency
        return a1 * math.sin(2.0 * math.pi * f1 * t), a2 * math.cos(2.0 * math.pi * f2 * t)

    def energy(self) -> float:
        """Kinetic plus potential energy [J] (zero hanging at rest)."""
        (m11, m12), (_, m22) = self.mass_matrix(self.q)
        w1, w2 = self.w
        _, _, _, k1, k2 = self._th
        kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)
        potential = k1 * (1.0 - math.cos(self.q[0])) + k2 * (1.0 - math.cos(self.q[0] +
                                                                            self.q[1]))
        return kinetic + potential

    def _accel(self, q1, q2, w1, w2, u1, u2, t):
        """``q_ddot = M^-1 (tau - C q_dot - g - f - d_s)``, eq. (sys)."""
        th1, th2, th3, k1, k2 = self._th
        c2, s2 = math.cos(q2), math.sin(q2)
        m11, m12, m22 = th1 + 2.0 * th2 * c2, th3 + th2 * c2, th3
        h = th2 * s2
        s12 = math.sin(q1 + q2)
        p = self.params
        ve = p.friction_smoothing_velocity
        (fv1, fv2), (fc1, fc2) = p.viscous_friction, p.coulomb_friction
        (a1, a2), (f1, f2) = p.disturbance_amplitude, p.disturbance_frequency
        r1 = (u1 + h * (2.0 * w1 * w2 + w2 * w2) - (k1 * math.sin(q1) + k2 * s12)
              - fv1 * w1 - fc1 * math.tanh(w1 / ve) - a1 * math.sin(2.0 * math.pi * f1 * t))
        r2 = (u2 - h * w1 * w1 - k2 * s12 - fv2 * w2 - fc2 * math.tanh(w2 / ve)
              - a2 * math.cos(2.0 * math.pi * f2 * t))
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    # -- sensing --------------------------------------------------------------------------

    @property
    def tip(self) -> tuple[float, float]:
        """The tip's ``(x, y)`` [m], the shoulder at the origin, y up."""
        return tip_of(self.params.link_lengths, self.q)

    def signals(self) -> list[float]:
        """Return the values of :data:`SIGNALS` now."""
        x, y = self.tip
        return [self.q[0], self.q[1], self.w[0], self.w[1], x, y, float(self.payload_on),
                self.params.payload_mass if self.payload_on else 0.0]

    def payload(self) -> tuple[bool, float, float]:
        """``(on, mass [kg], position)``: at the tip, so the position is NaN (no deck)."""
        return self.payload_on, self.params.payload_mass if self.payload_on else 0.0, math.nan

    # -- dynamics -------------------------------------------------------------------------

    def step(self, tau: Sequence[float], dt: float) -> None:
        """Hold the joint torques ``tau`` [N m] for ``dt`` s; RK4 steps of eq. (sys)."""
        u = [float(x) for x in tau]
        if len(u) != 2 or not all(map(math.isfinite, u)):
            raise InputError(f'tau = {list(tau)}: must be 2 finite numbers')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f'dt = {dt!r}: must be a finite number > 0')
        lim = self.params.torque_limit_nm
        clipped = [min(max(x, -m), m) for x, m in zip(u, lim)]
        self.saturated = clipped != u
        if self.saturated:
            self.saturated_steps += 1
        u1, u2 = self.tau_applied = clipped
        n_sub = max(1, math.ceil(dt * self.params.integration_rate_hz - 1e-9))
        h = dt / n_sub
        q1, q2 = self.q
        w1, w2 = self.w
        t0 = self.t
        acc = self._accel
        for i in range(n_sub):
            t = t0 + i * h
            if t >= self._next_switch - 1e-9:
                self._switch_payload()
            a1, b1 = acc(q1, q2, w1, w2, u1, u2, t)
            a2, b2 = acc(q1 + 0.5 * h * w1, q2 + 0.5 * h * w2, w1 + 0.5 * h * a1,
                         w2 + 0.5 * h * b1, u1, u2, t + 0.5 * h)
            a3, b3 = acc(q1 + 0.5 * h * (w1 + 0.5 * h * a1), q2 + 0.5 * h * (w2 + 0.5 * h * b1),
                         w1 + 0.5 * h * a2, w2 + 0.5 * h * b2, u1, u2, t + 0.5 * h)
            a4, b4 = acc(q1 + h * (w1 + 0.5 * h * a2), q2 + h * (w2 + 0.5 * h * b2),
                         w1 + h * a3, w2 + h * b3, u1, u2, t + h)
            # classical RK4 on (q, w): q's stages from the w stages
            q1 += h * (w1 + h * (a1 + a2 + a3) / 6.0)
            q2 += h * (w2 + h * (b1 + b2 + b3) / 6.0)
            w1 += h * (a1 + 2.0 * (a2 + a3) + a4) / 6.0
            w2 += h * (b1 + 2.0 * (b2 + b3) + b4) / 6.0
        self.t = t0 + dt
        while self.t >= self._next_switch - 1e-9:
            self._switch_payload()
        if not all(map(math.isfinite, (q1, q2, w1, w2))):
            self.w = [0.0, 0.0]
            self.tau_applied = [0.0, 0.0]
            self.faults += 1
            raise PlantFault(f'the step to t = {self.t:.3f} s gave a state that is not finite; '
                             'the joints are stopped where they were')
        self.q, self.w = [q1, q2], [w1, w2]

    def _switch_payload(self) -> None:
        p = self.params
        self.payload_on = not self.payload_on
        self._next_switch += p.payload_on_time if self.payload_on else p.payload_off_time
        self._set_inertia()
