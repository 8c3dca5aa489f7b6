"""
The parameters of both nodes: name, default, type, description, read-only flag.

One table serves ``asrc_run`` (name checks, ``--set`` routing, defaults) and the ROS nodes
(declarations and descriptors). Defaults come from the core's dataclasses, so a default lives in
one place; values are validated by those dataclasses, not here.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields
from typing import Any, Literal

from .laws import AsmcParams, AsrcParams, PidParams
from .plant import PlantParams

__all__ = ['ParamSpec', 'CONTROLLER', 'SIMULATOR', 'NODES', 'defaults']

Kind = Literal['double', 'double_array', 'integer', 'string', 'bool']


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node."""

    name: str
    default: Any
    kind: Kind
    description: str
    read_only: bool = False
    choices: tuple[str, ...] = ()


def _default(cls, name: str):
    for f in fields(cls):
        if f.name == name:
            if f.default is not MISSING:
                return f.default
            return f.default_factory()  # type: ignore[misc]
    raise KeyError(name)


def _as_array(value) -> list[float]:
    if isinstance(value, (int, float)):
        return [float(value)]
    return [float(v) for v in value]


def _d(cls, name, kind, description, **kw) -> ParamSpec:
    value = _default(cls, name)
    if kind == 'double_array':
        value = _as_array(value)
    elif kind == 'double':
        value = float(value)
    return ParamSpec(name, value, kind, description, **kw)


CONTROLLER: tuple[ParamSpec, ...] = (
    ParamSpec('controller', 'asrc', 'string', 'Control law: asrc | asmc | pid.',
              read_only=True, choices=('asrc', 'asmc', 'pid')),
    _d(AsrcParams, 'structure', 'string',
       "Uncertainty structure: 'special' (C = 0, Y = [1, |xi|], eqs. rho1, gain 13-23) or "
       "'general' (Y = [1, |xi|, |xi|^2], eqs. rho, gain 11-22).",
       read_only=True, choices=('special', 'general')),
    _d(AsrcParams, 'G', 'double_array',
       'ASRC gain G > 0 of eq. (input): 1 value (scalar), 2 (diagonal) or 4 (full, row-major).'),
    _d(AsrcParams, 'Omega', 'double_array',
       'Omega > 0 of e_f = e_dot + Omega e, eq. (r); ASRC and ASMC. 1, 2 or 4 values.'),
    _d(AsrcParams, 'varpi', 'double', 'ASRC boundary varpi > 0 of eq. (input).'),
    _d(AsrcParams, 'theta_hat0', 'double_array',
       'theta_hat_i(t0) > 0, eq. (init): 1 value for all, or one per entry (2 special, 3 general).'),
    _d(AsrcParams, 'gamma0', 'double', 'gamma(t0) > beta, eq. (init).'),
    _d(AsrcParams, 'alpha', 'double_array', 'alpha_i > 0 of eq. (gain 13)/(gain 11).'),
    _d(AsrcParams, 'alpha3', 'double', 'alpha_3 > 0 of eq. (gain 223)/(gain 222).'),
    _d(AsrcParams, 'beta', 'double', 'beta > 0: lower bound of gamma, eq. (low bound).'),
    _d(AsrcParams, 'varsigma', 'double', 'varsigma > 0: decay weight of gamma, eq. (gain 223).'),
    _d(AsmcParams, 'K_bar', 'double', 'ASMC adaptation rate K_bar > 0, eq. (asmc 1).'),
    _d(AsmcParams, 'K0', 'double', 'ASMC K(t0) > asmc_beta.'),
    _d(AsmcParams, 'epsilon', 'double', 'ASMC boundary epsilon > 0, eq. (asmc 1).'),
    _d(AsmcParams, 'asmc_beta', 'double', 'ASMC threshold beta > 0 of eq. (asmc 1).'),
    _d(PidParams, 'kp', 'double_array', 'PID proportional gain per wheel (1 or 2 values).'),
    _d(PidParams, 'ki', 'double_array', 'PID integral gain per wheel.'),
    _d(PidParams, 'kd', 'double_array', 'PID derivative gain per wheel.'),
    _d(PidParams, 'i_clamp', 'double_array', 'PID anti-windup: |ki * integral| <= i_clamp.'),
    ParamSpec('torque_limit', 0.0, 'double',
              'Symmetric limit on each commanded torque (paper units); 0: no limit.'),
    ParamSpec('rate_hz', 50.0, 'double', 'Control rate [Hz]; the paper samples at 20 ms.',
              read_only=True),
    ParamSpec('trajectory', 'circle', 'string', 'Desired wheel trajectory.',
              choices=('circle', 'lawnmower', 'straight')),
    ParamSpec('trajectory_offset', [math.pi / 10, math.pi / 10], 'double_array',
              'q^d(0) [rad] (right, left); the robot starts at 0.'),
    ParamSpec('circle_rates', [4.0, 3.0], 'double_array',
              'Circle: wheel speeds [rad/s] (right, left).'),
    ParamSpec('straight_rate', 3.0, 'double', 'Straight line: wheel speed [rad/s].'),
    ParamSpec('lawnmower_rate', 3.0, 'double', 'Lawn mower: common wheel speed [rad/s].'),
    ParamSpec('lawnmower_leg_time', 6.0, 'double', 'Lawn mower: straight leg [s].'),
    ParamSpec('lawnmower_turn_time', 3.0, 'double', 'Lawn mower: 180-degree turn [s].'),
    ParamSpec('lawnmower_ramp_time', 0.5, 'double', 'Lawn mower: smoothed edge [s].'),
    # ROS node only (asrc_run ignores them)
    ParamSpec('right_wheel_joint', 'right_wheel_joint', 'string',
              'JointState name of the right wheel.', read_only=True),
    ParamSpec('left_wheel_joint', 'left_wheel_joint', 'string',
              'JointState name of the left wheel.', read_only=True),
    ParamSpec('publish_on', 'joint_state', 'string',
              'joint_state: one command per arriving JointState (lowest latency, lockstep); '
              'timer: commands from a timer at rate_hz on the node clock.',
              read_only=True, choices=('joint_state', 'timer')),
    ParamSpec('sensor_timeout', 0.1, 'double',
              'No valid JointState for this long [s] -> zero torque until data returns.'),
)

_SIM_DOC = {
    'wheel_radius': 'Wheel radius r_w [m] (manufacturer: 0.097).',
    'track_width': 'Robot width b between the wheels [m] (manufacturer: 0.381).',
    'cm_offset': 'd: CM ahead of the axle midpoint, bare robot [m] (manufacturer: 0.02).',
    'base_mass': 'Mass of the bare robot [kg].',
    'base_inertia': 'Yaw inertia of the bare robot about its CM [kg m^2].',
    'wheel_inertia': 'I_w: wheel plus reflected motor inertia [kg m^2].',
    'torque_units_per_nm': 'kappa: command units (the paper\'s torque) per N m at the wheel.',
    'viscous_friction': 'Viscous friction per wheel [N m s/rad].',
    'coulomb_friction': 'Coulomb (rolling) friction per wheel, bare robot [N m].',
    'stribeck_friction': 'Extra static friction at rest (Stribeck) [N m].',
    'stribeck_velocity': 'Stribeck velocity [rad/s].',
    'friction_smoothing_velocity': 'tanh width of Coulomb friction through zero [rad/s].',
    'slip_ratio': 'Slip ratio at zero torque.',
    'slip_per_nm': 'Slip ratio per N m of wheel torque.',
    'slip_max': 'Largest slip ratio.',
    'disturbance_amplitude': 'Amplitudes of d_s [N m] (right, left).',
    'disturbance_frequency': 'Frequencies of d_s [Hz] (right, left).',
    'payload_mass': 'Periodic payload [kg] (paper: 3.5).',
    'payload_inertia': 'Payload yaw inertia about its own CM [kg m^2].',
    'payload_first_on': 'Time the payload is first put on [s].',
    'payload_on_time': 'Time the payload stays on [s] (paper: 5).',
    'payload_off_time': 'Time the payload stays off [s] (paper: 5).',
    'payload_positions': 'Deck positions, m ahead of the axle, used in turn.',
    'encoder_ppr': 'Encoder lines per motor revolution (paper: 500).',
    'encoder_quadrature': 'Counted edges per line (quadrature: 4).',
    'gear_ratio': 'Motor to wheel gear ratio.',
    'integration_rate_hz': 'Fixed integration rate [Hz], >= 1000.',
}


def _sim_kind(value) -> Kind:
    if isinstance(value, tuple):
        return 'double_array'
    if isinstance(value, int) and not isinstance(value, bool):
        return 'integer'
    return 'double'


SIMULATOR: tuple[ParamSpec, ...] = tuple(
    _d(PlantParams, f.name, _sim_kind(f.default), _SIM_DOC[f.name],
       read_only=f.name in ('wheel_radius', 'track_width', 'encoder_ppr', 'encoder_quadrature',
                            'gear_ratio', 'integration_rate_hz'))
    for f in fields(PlantParams)
) + (
    # ROS node only (asrc_run ignores them)
    ParamSpec('rate_hz', 50.0, 'double', 'JointState rate and plant step [Hz].',
              read_only=True),
    ParamSpec('command_timeout', 0.2, 'double',
              'No command for this long [s] -> zero torque (as p2os cmd_vel_timeout).'),
    ParamSpec('lockstep', False, 'bool',
              'Advance one period only when the command for it has arrived (or '
              'lockstep_timeout): deterministic, as fast as both processes allow.',
              read_only=True),
    ParamSpec('lockstep_timeout', 1.0, 'double',
              'Lockstep: wall seconds to wait for a command (once the first has come) before '
              'applying zero torque.'),
    ParamSpec('publish_clock', False, 'bool',
              'Publish /clock from simulated time (implied by lockstep).', read_only=True),
    ParamSpec('wait_for_subscribers', 1, 'integer',
              'Start stepping once /joint_states has this many subscribers.', read_only=True),
    ParamSpec('duration', 0.0, 'double',
              'Stop stepping after this much simulated time [s]; 0: run until stopped.',
              read_only=True),
    ParamSpec('right_wheel_joint', 'right_wheel_joint', 'string',
              'JointState name of the right wheel.', read_only=True),
    ParamSpec('left_wheel_joint', 'left_wheel_joint', 'string',
              'JointState name of the left wheel.', read_only=True),
    ParamSpec('odom_frame', 'odom', 'string', 'Frame of the odometry and paths.',
              read_only=True),
    ParamSpec('path_length', 600, 'integer',
              'Poses kept in each nav_msgs/Path (one per 0.1 s); 0: no paths.', read_only=True),
    ParamSpec('base_frame', 'base_link', 'string', 'Child frame of the odometry.',
              read_only=True),
)

#: node name -> its parameters; the node names are the YAML keys and the executables.
NODES: dict[str, tuple[ParamSpec, ...]] = {
    'asrc_controller': CONTROLLER,
    'asrc_simulator': SIMULATOR,
}


def defaults(node: str) -> dict[str, Any]:
    """Name -> default of every parameter of ``node``."""
    return {spec.name: spec.default for spec in NODES[node]}
