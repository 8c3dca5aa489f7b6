"""
The Pioneer 3-DX and the two-link arm in MuJoCo: contact physics behind the same Plant.

Both are :class:`~asrc_ros.core.plants.base.Plant` s with the same joints, encoders
(:mod:`~asrc_ros.core.plants.encoders`), motor limits, drivetrain friction, disturbance ``d_s``,
payload schedule and signals as their analytic twins (``pioneer3``, ``arm2``); only the
dynamics are MuJoCo's. The MJCF is a string built from the parameter dataclass
(:func:`pioneer3_mjcf`, :func:`arm2_mjcf`), so the parameters stay one source, and ``mujoco``
is imported when a plant is built, not when this module is.

``pioneer3_mujoco``: a chassis on a free joint, two drive wheels on hinges (spheres of radius
``r_w`` in frictional contact with the floor, Coulomb friction ``floor_friction``: slip
emerges from the contact, there is no slip model; elliptic friction cones, as pyramidal ones
slipped at a high friction), and frictionless ball casters ahead of and behind the axle (the
P3-DX's rear caster, and a front one: the CM ahead of the axle, ``d``, would tip it forward).
The mass properties are ``pioneer3``'s: total mass ``base_mass`` (chassis and wheels), its CM
``cm_offset`` ahead of the axle, yaw inertia ``base_inertia`` about that CM, ``I_w =
wheel_inertia`` about each axle (the wheel's ``wheel_spin_inertia`` plus the rotor's through
the gearhead, the hinge's armature). The payload is a body on the deck whose mass and position
switch on ``pioneer3``'s timer. The drivetrain friction ``f(w)`` of ``pioneer3`` (its Coulomb
part scaled by the weight) and ``d_s`` are joint torques, held over
each integration step; the motors saturate at ``torque_limit_nm``.

``arm2_mujoco``: ``arm2``'s links on two hinges in the vertical plane, gravity ``-z``, the
payload a point mass at the tip; without friction and ``d_s`` it is ``arm2`` to the
integrator's accuracy (a test holds it). Both integrate with MuJoCo's RK4 at
``integration_rate_hz``, the command held over the control period. A step that leaves a state
not finite (or that MuJoCo had to reset) is a :class:`~asrc_ros.core.plants.pioneer3.PlantFault`:
the plant stays where the step started, its joints stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Sequence

from .arm2 import G0, Arm2Params, tip_of
from ..params.checks import from_values, joint_names, param, payload_schedule, validate_fields
from .encoders import EncodedJoints, Encoders
from ..params.errors import InputError, ParameterError
from .odometry import Pose
from .pioneer3 import PlantFault, PlantParams, _friction

__all__ = ['Pioneer3MujocoParams', 'Pioneer3Mujoco', 'Arm2MujocoParams', 'Arm2Mujoco',
           'pioneer3_mjcf', 'arm2_mjcf']

#: the deck's height above the axle, where the payload's CM sits [m] (P3-DX: 0.237 m tall)
DECK_HEIGHT = 0.19


def _same(cls, name: str):
    """Declare the field ``name`` of ``cls`` again: its default, type, range, description."""
    f = next(f for f in fields(cls) if f.name == name)
    default = tuple(list(f.default)) if isinstance(f.default, tuple) else f.default
    return field(default=default, metadata=f.metadata)     # an equal default, not the same


def _f(x: float) -> str:
    return f'{x:.17g}'


@dataclass(frozen=True)
class Pioneer3MujocoParams:
    """The Pioneer 3-DX in MuJoCo: ``pioneer3``'s parameters (its defaults) and the contact's."""

    joints: tuple[str, ...] = _same(PlantParams, 'joints')
    wheel_radius: float = _same(PlantParams, 'wheel_radius')
    track_width: float = _same(PlantParams, 'track_width')
    cm_offset: float = param(0.02, 'double', 'd: CM ahead of the axle midpoint, bare robot '
                             '(manufacturer: 0.02).', lo=-0.15, hi=0.15, unit='m')
    base_mass: float = _same(PlantParams, 'base_mass')
    base_inertia: float = _same(PlantParams, 'base_inertia')
    wheel_inertia: float = _same(PlantParams, 'wheel_inertia')
    wheel_mass: float = param(0.4, 'double', 'Mass of each drive wheel (part of base_mass).',
                              lo=1e-3, hi=100.0, unit='kg', read_only=True)
    wheel_spin_inertia: float = param(0.002, 'double', 'The wheel\'s own inertia about its '
                                      'axle, part of wheel_inertia (the rest is the rotor\'s '
                                      'through the gearhead: the hinge\'s armature).', lo=1e-6,
                                      hi=10.0, unit='kg m^2', read_only=True)
    caster_positions: tuple[float, ...] = param(
        (-0.2, 0.2), 'double_array', 'Frictionless ball casters, metres ahead of the axle: the '
        'P3-DX\'s rear caster and a front one (the CM ahead of the axle would tip it).',
        lo=-0.5, hi=0.5, unit='m', read_only=True)
    caster_radius: float = param(0.04, 'double', 'Radius of the ball casters.', lo=0.005,
                                 hi=0.09, unit='m', read_only=True)
    floor_friction: float = param(1.0, 'double', 'Sliding friction coefficient of the wheels '
                                  'on the floor (rubber on concrete: about 1).', lo=0.01,
                                  hi=100.0)
    contact_time_constant: float = param(0.005, 'double', 'Stiffness of the wheel contacts: '
                                         'MuJoCo\'s solref time constant (>= two integration '
                                         'steps).', lo=1e-3, hi=0.1, unit='s', read_only=True)
    torque_limit_nm: float = _same(PlantParams, 'torque_limit_nm')
    viscous_friction: float = _same(PlantParams, 'viscous_friction')
    coulomb_friction: float = _same(PlantParams, 'coulomb_friction')
    stribeck_friction: float = _same(PlantParams, 'stribeck_friction')
    stribeck_velocity: float = _same(PlantParams, 'stribeck_velocity')
    friction_smoothing_velocity: float = _same(PlantParams, 'friction_smoothing_velocity')
    disturbance_amplitude: tuple[float, float] = _same(PlantParams, 'disturbance_amplitude')
    disturbance_frequency: tuple[float, float] = _same(PlantParams, 'disturbance_frequency')
    payload_mass: float = _same(PlantParams, 'payload_mass')
    payload_inertia: float = _same(PlantParams, 'payload_inertia')
    payload_first_on: float = _same(PlantParams, 'payload_first_on')
    payload_on_time: float = _same(PlantParams, 'payload_on_time')
    payload_off_time: float = _same(PlantParams, 'payload_off_time')
    payload_positions: tuple[float, ...] = _same(PlantParams, 'payload_positions')
    velocity_window: float = _same(PlantParams, 'velocity_window')
    encoder_ppr: int = _same(PlantParams, 'encoder_ppr')
    encoder_quadrature: int = _same(PlantParams, 'encoder_quadrature')
    gear_ratio: float = _same(PlantParams, 'gear_ratio')
    integration_rate_hz: float = _same(PlantParams, 'integration_rate_hz')

    def __post_init__(self) -> None:
        validate_fields(self)
        joint_names('joints', self.joints, 2)
        payload_schedule(self.payload_mass, self.payload_on_time, self.payload_off_time)
        if self.base_mass <= 2.0 * self.wheel_mass:
            raise ParameterError('base_mass', self.base_mass,
                                 f'must be > 2 wheel_mass = {2.0 * self.wheel_mass:g}')
        if self.wheel_spin_inertia > self.wheel_inertia:
            raise ParameterError('wheel_spin_inertia', self.wheel_spin_inertia,
                                 f'must be <= wheel_inertia = {self.wheel_inertia:g}')
        if self.caster_radius > self.wheel_radius:
            raise ParameterError('caster_radius', self.caster_radius,
                                 f'must be <= wheel_radius = {self.wheel_radius:g}')
        if self.contact_time_constant < 2.0 / self.integration_rate_hz:
            raise ParameterError('contact_time_constant', self.contact_time_constant,
                                 'must be >= two integration steps, 2 / integration_rate_hz '
                                 f'= {2.0 / self.integration_rate_hz:g} s')
        if _chassis(self)[3] <= 0.0:
            raise ParameterError('base_inertia', self.base_inertia,
                                 'must exceed the wheels\' share of the yaw inertia, '
                                 f'{self.base_inertia - _chassis(self)[3]:.6g} kg m^2')

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per wheel revolution."""
        return self.encoder_ppr * self.encoder_quadrature * self.gear_ratio

    @classmethod
    def from_values(cls, values: dict) -> 'Pioneer3MujocoParams':
        """From a simulator's parameters (``pioneer3_mujoco.floor_friction`` ...)."""
        return from_values(cls, values, 'pioneer3_mujoco')


def _chassis(p: Pioneer3MujocoParams) -> tuple[float, float, float, float]:
    """
    ``(m_c, x_c, I_t, J_c)``: the chassis' mass, CM ahead of the axle and yaw inertia.

    Chosen so that chassis plus wheels have ``pioneer3``'s mass properties: mass
    ``base_mass``, CM ``cm_offset`` ahead of the axle, yaw inertia ``base_inertia`` about it
    (``I_t``: a wheel's inertia about a diameter, a thin disc's ``I_spin / 2``).
    """
    m, d, mw = p.base_mass, p.cm_offset, p.wheel_mass
    m_c = m - 2.0 * mw
    x_c = m * d / m_c                              # the wheels sit on the axle
    i_t = 0.5 * p.wheel_spin_inertia
    wheels = 2.0 * (i_t + mw * (0.25 * p.track_width ** 2 + d * d))
    return m_c, x_c, i_t, p.base_inertia - m_c * (x_c - d) ** 2 - wheels


def pioneer3_mjcf(p: Pioneer3MujocoParams) -> str:
    """Return the MJCF of the robot (the payload's body massless: the plant switches it)."""
    r, b, rc = p.wheel_radius, p.track_width, p.caster_radius
    m_c, x_c, i_t, j_c = _chassis(p)
    arm = p.wheel_inertia - p.wheel_spin_inertia
    casters = '\n'.join(
        f'      <geom name="caster{i}" type="sphere" size="{_f(rc)}" '
        f'pos="{_f(x)} 0 {_f(rc - r)}" condim="1" priority="1" contype="1" conaffinity="0"/>'
        for i, x in enumerate(p.caster_positions))
    wheels = '\n'.join(
        f'''      <body name="wheel_{side}" pos="0 {_f(y)} 0">
        <joint name="{side}" type="hinge" axis="0 1 0" armature="{_f(arm)}"/>
        <inertial pos="0 0 0" mass="{_f(p.wheel_mass)}"
                  diaginertia="{_f(i_t)} {_f(p.wheel_spin_inertia)} {_f(i_t)}"/>
        <geom type="sphere" size="{_f(r)}" friction="{_f(p.floor_friction)} 0 0"
              condim="3" contype="1" conaffinity="0" solref="{_f(p.contact_time_constant)} 1"/>
      </body>''' for side, y in (('right', -0.5 * b), ('left', 0.5 * b)))
    return f'''<mujoco model="pioneer3_mujoco">
  <option timestep="{_f(1.0 / p.integration_rate_hz)}" integrator="RK4" cone="elliptic"
          gravity="0 0 {-G0}"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="{_f(p.floor_friction)} 0 0"
          condim="3" contype="0" conaffinity="1"/>
    <body name="chassis" pos="0 0 {_f(r)}">
      <freejoint/>
      <inertial pos="{_f(x_c)} 0 0.05" mass="{_f(m_c)}"
                diaginertia="{_f(j_c)} {_f(j_c)} {_f(j_c)}"/>
{casters}
{wheels}
      <body name="payload" pos="0 0 {DECK_HEIGHT}">
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
'''


def arm2_mjcf(p: Arm2Params) -> str:
    """Return the MJCF of the arm: ``q_1`` from the downward vertical, ``q_2`` relative."""
    (l1, l2), (m1, m2) = p.link_lengths, p.link_masses
    (lc1, lc2), (i1, i2) = p.com_distances, p.link_inertias
    return f'''<mujoco model="arm2_mujoco">
  <option timestep="{_f(1.0 / p.integration_rate_hz)}" integrator="RK4" gravity="0 0 {-G0}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1">
      <joint name="shoulder" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 {_f(-lc1)}" mass="{_f(m1)}" diaginertia="{_f(i1)} {_f(i1)} {_f(i1)}"/>
      <body name="link2" pos="0 0 {_f(-l1)}">
        <joint name="elbow" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 {_f(-lc2)}" mass="{_f(m2)}"
                  diaginertia="{_f(i2)} {_f(i2)} {_f(i2)}"/>
        <body name="payload" pos="0 0 {_f(-l2)}">
          <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
'''


class _MujocoPlant(EncodedJoints):
    """What both MuJoCo plants share: the model, the held command, faults, payload timer."""

    labels: tuple[str, ...] = ()
    _DOFS: tuple[str, ...] = ()          # the joints' names in the MJCF, in order

    def __init__(self, params) -> None:
        import mujoco                    # only here: the core imports without it
        self._mj = mujoco
        self.params = params
        self.model = mujoco.MjModel.from_xml_string(self._mjcf())
        self.data = mujoco.MjData(self.model)
        self._qadr = [int(self.model.jnt_qposadr[self.model.joint(n).id]) for n in self._DOFS]
        self._dadr = [int(self.model.jnt_dofadr[self.model.joint(n).id]) for n in self._DOFS]
        self._payload_id = self.model.body('payload').id
        self._scratch = mujoco.MjData(self.model)
        self.payload_on, self._payload_index = False, -1
        self._q0 = self._initial_qpos()
        self.reset()

    def _mjcf(self) -> str:
        raise NotImplementedError

    def _initial_qpos(self):
        return self.data.qpos.copy()

    @property
    def joints(self) -> tuple[str, ...]:
        """The JointState names of the joints."""
        return self.params.joints

    def reset(self) -> None:
        """At rest at ``t = 0``, joints at 0, no payload."""
        p = self.params
        mujoco = self._mj
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._q0
        self.t = 0.0
        self.tau_applied = [0.0, 0.0]
        self.saturated = False
        self.saturated_steps = 0
        self.faults = 0
        self.payload_on = False
        self._payload_index = -1
        self._next_switch = p.payload_first_on if p.payload_mass > 0.0 else math.inf
        self.encoders = Encoders(self._counts_per_turn(), p.velocity_window)
        self._write_model()
        mujoco.mj_forward(self.model, self.data)
        self._after_step()

    def _counts_per_turn(self) -> float:
        raise NotImplementedError

    def _write_model(self) -> None:
        """Write the parameters that may change while running (and the payload) into the model."""
        raise NotImplementedError

    def _forces(self, t: float, u: Sequence[float]) -> tuple[float, float]:
        """Return the joint torques over the next integration step: ``u - f(w) - d_s(t)``."""
        raise NotImplementedError

    def _after_step(self) -> None:
        """Update what the plant reports from MuJoCo's state (after every control period)."""

    @property
    def q(self) -> list[float]:
        """True joint angles [rad]."""
        return [float(self.data.qpos[a]) for a in self._qadr]

    @property
    def w(self) -> list[float]:
        """True joint rates [rad/s]."""
        return [float(self.data.qvel[a]) for a in self._dadr]

    def _switch_payload(self) -> None:
        p = self.params
        self.payload_on = not self.payload_on
        if self.payload_on:
            self._payload_index += 1
        self._next_switch += p.payload_on_time if self.payload_on else p.payload_off_time
        self._write_model()

    def _limit(self) -> tuple[float, float]:
        lim = self.params.torque_limit_nm
        return (lim, lim) if isinstance(lim, float) else tuple(lim)

    def step(self, tau: Sequence[float], dt: float) -> None:
        """
        Hold the joint torques ``tau`` [N m] for ``dt`` seconds and integrate (MuJoCo's RK4).

        Clipped to the motors' ``torque_limit_nm`` (``saturated``); ``dt`` split into the
        fewest equal steps not longer than ``1 / integration_rate_hz``, the payload switched
        at the first step due. Raises InputError (nothing changes) or PlantFault (the plant
        stays where the step started, joints stopped), as ``pioneer3`` and ``arm2``.
        """
        u = [float(x) for x in tau]
        if len(u) != 2 or not all(map(math.isfinite, u)):
            raise InputError(f'tau = {list(tau)}: must be 2 finite numbers')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f'dt = {dt!r}: must be a finite number > 0')
        clipped = [min(max(x, -m), m) for x, m in zip(u, self._limit())]
        self.saturated = clipped != u
        if self.saturated:
            self.saturated_steps += 1
        self.tau_applied = clipped
        mujoco, model, data = self._mj, self.model, self.data
        n_sub = max(1, math.ceil(dt * self.params.integration_rate_hz - 1e-9))
        h = dt / n_sub
        model.opt.timestep = h
        qpos0, t0 = data.qpos.copy(), self.t
        bad = [mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
               mujoco.mjtWarning.mjWARN_BADQACC]
        for i in bad:                    # MuJoCo resets the state on one, and counts it
            data.warning[i].number = 0
        r_adr, l_adr = self._dadr
        for i in range(n_sub):
            t = t0 + i * h
            while t >= self._next_switch - 1e-9:
                self._switch_payload()
            data.qfrc_applied[r_adr], data.qfrc_applied[l_adr] = self._forces(t, clipped)
            mujoco.mj_step(model, data)
        self.t = t0 + dt
        while self.t >= self._next_switch - 1e-9:     # a change due now shows from now on
            self._switch_payload()
        finite = all(map(math.isfinite, data.qpos)) and all(map(math.isfinite, data.qvel))
        if not finite or any(data.warning[i].number for i in bad):
            data.qpos[:] = qpos0
            data.qvel[:] = 0.0
            data.qacc_warmstart[:] = 0.0
            mujoco.mj_forward(model, data)
            self.tau_applied = [0.0, 0.0]
            self.faults += 1
            raise PlantFault(f'the step to t = {self.t:.3f} s gave a state that is not finite; '
                             'the joints are stopped where they were')
        self._after_step()

    def _check_fixed(self, params, names: Sequence[str]) -> None:
        for name in names:
            if getattr(params, name) != getattr(self.params, name):
                raise ParameterError(name, getattr(params, name), 'cannot change while running')


class Pioneer3Mujoco(_MujocoPlant):
    """
    The Pioneer 3-DX in MuJoCo (see the module docstring); the signals are ``pioneer3``'s.

    ``slip_r``, ``slip_l``: the longitudinal slip the contact gave at the end of the last step,
    ``1 - v_i / (r_w w_i)`` (``v_i`` the wheel centre's speed along the heading); 0 at rest.
    """

    kind = 'pioneer3_mujoco'
    MOBILE = True
    LEGACY_NAMES = False             # no flat names of asrc_ros 0.1
    METRIC = 'rms_ep_m'
    labels = ('r', 'l')
    SIGNALS = ('q_true_r', 'q_true_l', 'q_dot_true_r', 'q_dot_true_l', 'x_truth', 'y_truth',
               'phi_truth', 'payload_on', 'payload_x', 'mass', 'slip_r', 'slip_l')
    _DOFS = ('right', 'left')

    def __init__(self, params: Pioneer3MujocoParams | None = None) -> None:
        super().__init__(params if params is not None else Pioneer3MujocoParams())

    wheel_radius = property(lambda self: self.params.wheel_radius, doc='r_w [m].')
    track_width = property(lambda self: self.params.track_width, doc='b [m].')
    cm_offset = property(lambda self: self.params.cm_offset, doc='d [m], bare robot.')

    def _mjcf(self) -> str:
        return pioneer3_mjcf(self.params)

    def _counts_per_turn(self) -> float:
        return self.params.counts_per_rev

    def _initial_qpos(self):
        """Return the robot at rest on the floor at pose 0, its wheels at 0 (settled 0.5 s)."""
        mujoco, model, data = self._mj, self.model, self.data
        self._write_model()
        for _ in range(int(round(0.5 * self.params.integration_rate_hz))):
            mujoco.mj_step(model, data)
        q0 = data.qpos.copy()
        q0[0:2] = 0.0                                      # x, y of the axle midpoint
        for a in self._qadr:
            q0[a] = 0.0
        return q0

    def set_params(self, params: Pioneer3MujocoParams) -> None:
        """Take a new profile from now on, keeping the state; the model's shape stays fixed."""
        self._check_fixed(params, ('joints', 'wheel_radius', 'track_width', 'wheel_mass',
                                   'wheel_spin_inertia', 'caster_positions', 'caster_radius',
                                   'contact_time_constant', 'encoder_ppr',
                                   'encoder_quadrature', 'gear_ratio', 'integration_rate_hz'))
        self.params = params
        self._write_model()
        self._mj.mj_forward(self.model, self.data)

    @property
    def payload_x(self) -> float | None:
        """Deck position of the payload [m ahead of the axle], or None."""
        if not self.payload_on:
            return None
        positions = self.params.payload_positions
        return positions[self._payload_index % len(positions)]

    def _write_model(self) -> None:
        p, model = self.params, self.model
        m_c, x_c, _, j_c = _chassis(p)
        chassis = model.body('chassis').id
        model.body_mass[chassis] = m_c
        model.body_ipos[chassis] = (x_c, 0.0, 0.05)
        model.body_inertia[chassis] = (j_c, j_c, j_c)
        for a in self._dadr:
            model.dof_armature[a] = p.wheel_inertia - p.wheel_spin_inertia
        for g in range(model.ngeom):
            if model.geom_condim[g] == 3:                  # the floor and the wheels
                model.geom_friction[g, 0] = p.floor_friction
        px, pid = self.payload_x, self._payload_id
        on = px is not None and p.payload_mass > 0.0
        model.body_mass[pid] = p.payload_mass if on else 0.0
        model.body_ipos[pid] = (px if on else 0.0, 0.0, 0.0)
        model.body_inertia[pid] = (p.payload_inertia,) * 3 if on else (0.0,) * 3
        self.mass = p.base_mass + (p.payload_mass if on else 0.0)
        self._coulomb = p.coulomb_friction * self.mass / p.base_mass   # scaled by the weight
        self._mj.mj_setConst(model, self._scratch)         # the solver's mass-derived constants

    def _forces(self, t: float, u: Sequence[float]) -> tuple[float, float]:
        p = self.params
        (a_r, a_l), (f_r, f_l) = p.disturbance_amplitude, p.disturbance_frequency
        args = (p.viscous_friction, self._coulomb, p.stribeck_friction,
                1.0 / p.stribeck_velocity, 1.0 / p.friction_smoothing_velocity)
        w_r, w_l = self.data.qvel[self._dadr[0]], self.data.qvel[self._dadr[1]]
        # eq. (sys w2)'s f(q_dot) + d_s, as a joint torque: pioneer3's formula
        return (u[0] - _friction(float(w_r), *args) - a_r * math.sin(2.0 * math.pi * f_r * t),
                u[1] - _friction(float(w_l), *args) - a_l * math.cos(2.0 * math.pi * f_l * t))

    def _after_step(self) -> None:
        data = self.data
        x, y = float(data.qpos[0]), float(data.qpos[1])
        qw, qx, qy, qz = (float(v) for v in data.qpos[3:7])
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        last = getattr(self, '_phi', 0.0) if self.t > 0.0 else 0.0
        self._phi = last + math.remainder(yaw - last, 2.0 * math.pi)    # unwrapped heading
        self._xy = (x, y)
        # the wheel centres' speeds along the heading: v_i = v - wz y_i, y_i = -+ b / 2
        v = float(data.qvel[0]) * math.cos(self._phi) + float(data.qvel[1]) * math.sin(self._phi)
        half = 0.5 * self.params.track_width * float(data.qvel[5])     # yaw rate (body z)
        r = self.params.wheel_radius
        self.slip = [1.0 - vi / (r * w) if abs(r * w) > 1e-3 else 0.0
                     for vi, w in zip((v + half, v - half), self.w)]

    @property
    def pose(self) -> Pose:
        """Ground-truth pose of the reference point ``cm_offset`` ahead of the axle."""
        d = self.params.cm_offset
        (x, y), phi = self._xy, self._phi
        return Pose(x + d * math.cos(phi), y + d * math.sin(phi), phi)

    def signals(self) -> list[float]:
        """Return the values of :data:`SIGNALS` now (the slip: at the last step's end)."""
        pose = self.pose
        (qr, ql), (wr, wl) = self.q, self.w
        px = self.payload_x
        return [qr, ql, wr, wl, pose.x, pose.y, pose.phi, float(self.payload_on),
                px if px is not None else math.nan, self.mass, self.slip[0], self.slip[1]]

    def payload(self) -> tuple[bool, float, float]:
        """``(on, mass [kg], deck position [m] or NaN)``."""
        x = self.payload_x
        return self.payload_on, self.mass - self.params.base_mass, \
            x if x is not None else math.nan


@dataclass(frozen=True)
class Arm2MujocoParams:
    """The two-link arm in MuJoCo: ``arm2``'s parameters and defaults, field for field."""

    joints: tuple[str, ...] = _same(Arm2Params, 'joints')
    link_lengths: tuple[float, float] = _same(Arm2Params, 'link_lengths')
    link_masses: tuple[float, float] = _same(Arm2Params, 'link_masses')
    com_distances: tuple[float, float] = _same(Arm2Params, 'com_distances')
    link_inertias: tuple[float, float] = _same(Arm2Params, 'link_inertias')
    viscous_friction: tuple[float, float] = _same(Arm2Params, 'viscous_friction')
    coulomb_friction: tuple[float, float] = _same(Arm2Params, 'coulomb_friction')
    friction_smoothing_velocity: float = _same(Arm2Params, 'friction_smoothing_velocity')
    torque_limit_nm: tuple[float, float] = _same(Arm2Params, 'torque_limit_nm')
    disturbance_amplitude: tuple[float, float] = _same(Arm2Params, 'disturbance_amplitude')
    disturbance_frequency: tuple[float, float] = _same(Arm2Params, 'disturbance_frequency')
    payload_mass: float = _same(Arm2Params, 'payload_mass')
    payload_first_on: float = _same(Arm2Params, 'payload_first_on')
    payload_on_time: float = _same(Arm2Params, 'payload_on_time')
    payload_off_time: float = _same(Arm2Params, 'payload_off_time')
    encoder_counts: int = _same(Arm2Params, 'encoder_counts')
    velocity_window: float = _same(Arm2Params, 'velocity_window')
    integration_rate_hz: float = _same(Arm2Params, 'integration_rate_hz')

    def __post_init__(self) -> None:
        validate_fields(self)
        Arm2Params(**{f.name: getattr(self, f.name) for f in fields(self)})   # arm2's checks

    @classmethod
    def from_values(cls, values: dict) -> 'Arm2MujocoParams':
        """From a simulator's parameters (``arm2_mujoco.link_masses`` ...)."""
        return from_values(cls, values, 'arm2_mujoco')


class Arm2Mujoco(_MujocoPlant):
    """The two-link arm in MuJoCo (see the module docstring); the signals are ``arm2``'s."""

    kind = 'arm2_mujoco'
    MOBILE = False
    LEGACY_NAMES = False             # no flat names of asrc_ros 0.1
    METRIC = 'rms_e_rad'
    labels = ('1', '2')
    SIGNALS = ('q_true_1', 'q_true_2', 'q_dot_true_1', 'q_dot_true_2', 'x_tip', 'y_tip',
               'payload_on', 'payload_mass')
    _DOFS = ('shoulder', 'elbow')

    def __init__(self, params: Arm2MujocoParams | None = None) -> None:
        super().__init__(params if params is not None else Arm2MujocoParams())

    def _mjcf(self) -> str:
        return arm2_mjcf(self.params)

    def _counts_per_turn(self) -> float:
        return self.params.encoder_counts

    def set_params(self, params: Arm2MujocoParams) -> None:
        """Take a new profile from now on, keeping the state; the link lengths stay fixed."""
        self._check_fixed(params, ('joints', 'link_lengths', 'encoder_counts',
                                   'integration_rate_hz'))
        self.params = params
        self._write_model()

    def _write_model(self) -> None:
        p, model = self.params, self.model
        for name, m, lc, i in zip(('link1', 'link2'), p.link_masses, p.com_distances,
                                  p.link_inertias):
            b = model.body(name).id
            model.body_mass[b], model.body_ipos[b], model.body_inertia[b] = m, (0, 0, -lc), i
        model.body_mass[self._payload_id] = p.payload_mass if self.payload_on else 0.0
        self._mj.mj_setConst(model, self._scratch)

    def _forces(self, t: float, u: Sequence[float]) -> tuple[float, float]:
        p = self.params
        ve = p.friction_smoothing_velocity
        (a1, a2), (f1, f2) = p.disturbance_amplitude, p.disturbance_frequency
        d_s = (a1 * math.sin(2.0 * math.pi * f1 * t), a2 * math.cos(2.0 * math.pi * f2 * t))
        # eq. (sys)'s f(q_dot) + d_s as joint torques, arm2's formula
        return tuple(x - fv * w - fc * math.tanh(w / ve) - d
                     for x, fv, fc, w, d in zip(u, p.viscous_friction, p.coulomb_friction,
                                                self.w, d_s))

    @property
    def tip(self) -> tuple[float, float]:
        """The tip's ``(x, y)`` [m], the shoulder at the origin, y up."""
        return tip_of(self.params.link_lengths, self.q)

    def signals(self) -> list[float]:
        """Return the values of :data:`SIGNALS` now."""
        (q1, q2), (w1, w2) = self.q, self.w
        x, y = self.tip
        return [q1, q2, w1, w2, x, y, float(self.payload_on),
                self.params.payload_mass if self.payload_on else 0.0]

    def payload(self) -> tuple[bool, float, float]:
        """``(on, mass [kg], position)``: at the tip, so the position is NaN (no deck)."""
        return self.payload_on, self.params.payload_mass if self.payload_on else 0.0, math.nan
