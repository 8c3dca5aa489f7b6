"""
The parameters of both nodes: name, default, type, description, range, read-only flag.

Generated from the core's parameter dataclasses (:func:`asrc_ros.core.checks.param` puts
each field's type, description and range in its metadata), so a parameter is described in
one place and the range the ROS descriptor shows (``ros2 param describe``) is the range the
core enforces. One table serves ``asrc_run`` (name checks, ``--set`` routing, defaults) and the
ROS nodes (declarations and descriptors); values are validated by the dataclasses
(:func:`validate`), the same way at start-up and live.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from typing import Any

from .checks import Kind, Spec, from_values, param, validate_fields
from .errors import ParameterError
from .laws import LAW_PARAMS
from .monitor import DiagnosticsParams, PreviewParams
from .plants import DEFAULT_PLANT, PLANTS
from .references import CmdVelParams
from .session import ControllerConfig, SessionParams
from .trajectories import GROUP as TRAJECTORY
from .trajectories import TrajectoryParams

__all__ = ['ParamSpec', 'CONTROLLER', 'SIMULATOR', 'NODES', 'defaults', 'SimulatorNodeParams',
           'validate', 'SimulatorConfig', 'CONTROLLER_GROUPS', 'SIMULATOR_GROUPS']


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node."""

    name: str
    default: Any
    kind: Kind
    description: str
    read_only: bool = False
    choices: tuple[str, ...] = ()
    lo: float | None = None
    hi: float | None = None
    constraint: str = ''


@dataclass(frozen=True)
class SimulatorNodeParams:
    """The simulator node's own parameters (the plant, timing, lockstep, frames)."""

    plant: str = param(DEFAULT_PLANT, 'string', 'The simulated plant, its parameters under '
                       f"its name (<plant>.*): {' | '.join(PLANTS)}.",
                       choices=tuple(PLANTS), read_only=True)
    rate_hz: float = param(50.0, 'double', 'JointState rate and plant step.', lo=1.0,
                           hi=10000.0, unit='Hz', read_only=True)
    command_timeout: float = param(0.2, 'double', 'No command for longer than this -> zero '
                                   'torque (as p2os cmd_vel_timeout; >= one period).', lo=1e-3,
                                   hi=5.0, unit='s')
    lockstep: bool = param(False, 'bool', 'Advance one period only when the command for it has '
                           'arrived (or lockstep_timeout): deterministic, as fast as both '
                           'processes allow.', read_only=True)
    lockstep_timeout: float = param(1.0, 'double', 'Lockstep: wall seconds to wait for a '
                                    'command (once the first has come) before applying zero '
                                    'torque.', lo=1e-3, hi=60.0, unit='s')
    publish_clock: bool = param(False, 'bool', 'Publish /clock from simulated time (the '
                                "domain's time source: one simulator at most; for use_sim_time "
                                'nodes).', read_only=True)
    wait_for_subscribers: int = param(1, 'integer', 'Start stepping once joint_states has this '
                                      'many subscribers and, if any, a wheel_torques publisher '
                                      'has matched (at most 5 s more) and its first command '
                                      'has arrived (the first sample sent again until then, '
                                      'at most 5 s).', lo=0, hi=1000, read_only=True)
    duration: float = param(0.0, 'double', 'Stop stepping after this much simulated time; 0: '
                            'run until stopped.', lo=0.0, hi=1e7, unit='s', read_only=True)
    monitor_rate_hz: float = param(0.0, 'double', 'Rate of odom, ground_truth and ~/payload, '
                                   'which the loop does not need; 0: every period. About 50 '
                                   'for rates of hundreds of Hz.', lo=0.0, hi=10000.0,
                                   unit='Hz', read_only=True)
    odom_frame: str = param('odom', 'string', 'Mobile base: frame of the odometry and paths.',
                            read_only=True)
    path_length: int = param(600, 'integer', 'Mobile base: poses kept in each nav_msgs/Path '
                             '(one per 0.1 s); 0: no paths.', lo=0, hi=100_000, read_only=True)
    base_frame: str = param('base_link', 'string', 'Mobile base: child frame of the odometry.',
                            read_only=True)
    command_joints: tuple[str, ...] = param(
        (), 'string_array', "The joints of a command's entries, in order (an effort "
        "controller's joints); empty: the plant's joints, in its order.", read_only=True)
    joint_state_names: tuple[str, ...] = param(
        (), 'string_array', 'The joints joint_states lists, in order, as a '
        "joint_state_broadcaster lists all of a robot's: every joint of the plant, and others "
        "(a caster ...) at rest; empty: the plant's joints.", read_only=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        period = 1.0 / self.rate_hz
        if self.command_timeout < period:
            raise ParameterError('command_timeout', self.command_timeout,
                                 f'must be >= one period, 1 / rate_hz = {period:g} s')


@dataclass(frozen=True)
class SimulatorConfig:
    """
    Every parameter of the simulator, validated as a whole.

    The node's, and every plant's (``pioneer3.*``, ``arm2.*``; a value one plant would refuse is
    refused whichever runs).
    """

    node: SimulatorNodeParams
    plants: dict

    @classmethod
    def from_values(cls, values: dict) -> 'SimulatorConfig':
        """From the simulator's ``name -> value`` parameters; raises ParameterError."""
        return cls(from_values(SimulatorNodeParams, values),
                   {kind: from_values(p_cls, values, kind) for kind, (p_cls, _) in
                    PLANTS.items()})

    def __post_init__(self) -> None:
        joints = tuple(self.plant.joints)
        command, listed = self.node.command_joints, self.node.joint_state_names
        if command and sorted(command) != sorted(joints):
            raise ParameterError('command_joints', list(command),
                                 f"must be the plant's joints {list(joints)} in some order")
        if listed and (len(set(listed)) != len(listed) or not set(joints) <= set(listed)
                       or not all(listed)):
            raise ParameterError('joint_state_names', list(listed),
                                 f"must be different names including the plant's joints "
                                 f'{list(joints)}')

    @property
    def kind(self) -> str:
        """The plant simulated."""
        return self.node.plant

    @property
    def plant(self):
        """The parameters of the plant simulated."""
        return self.plants[self.kind]


def _ros_default(value, kind: str):
    if kind == 'double_array':
        return [float(value)] if isinstance(value, (int, float)) else [float(v) for v in value]
    if kind == 'double':
        return float(value)
    return value


def _specs(groups) -> tuple[ParamSpec, ...]:
    """Return the ParamSpecs of the declared fields of each ``(group, dataclass)``.

    a field ``f`` of group ``g`` is the parameter ``g.f`` (nested YAML ``g: {f: ...}``), of group
    '' ``f``.
    """
    out = []
    for group, cls in groups:
        for f in fields(cls):
            spec: Spec | None = f.metadata.get('spec')
            if spec is None or getattr(spec, 'internal', False):
                continue
            default = f.default if f.default is not MISSING else f.default_factory()
            out.append(ParamSpec(f'{group}.{f.name}' if group else f.name,
                                 _ros_default(default, spec.kind), spec.kind,
                                 spec.describe(), spec.read_only, spec.choices,
                                 spec.lo if not spec.gain_matrix else -spec.hi,
                                 spec.hi, spec.constraint()))
    return tuple(out)


#: the controller's parameter groups: the session's own (top level), each law's, the
#: trajectory's, the velocity reference's
CONTROLLER_GROUPS = (('', SessionParams), *LAW_PARAMS.items(), (TRAJECTORY, TrajectoryParams),
                     ('cmd_vel', CmdVelParams), ('diagnostics', DiagnosticsParams),
                     ('preview', PreviewParams))
#: the simulator's: the node's own, each plant's
SIMULATOR_GROUPS = (('', SimulatorNodeParams),
                    *((kind, p_cls) for kind, (p_cls, _) in PLANTS.items()))
#: the controller's parameters (``controller``, ``rate_hz`` ..., ``asrc.varpi`` ...)
CONTROLLER: tuple[ParamSpec, ...] = _specs(CONTROLLER_GROUPS)
#: the simulator's parameters (``plant``, ``rate_hz`` ..., ``pioneer3.base_mass`` ...)
SIMULATOR: tuple[ParamSpec, ...] = _specs(SIMULATOR_GROUPS)

#: node name -> its parameters; the node names are the YAML keys and the executables.
NODES: dict[str, tuple[ParamSpec, ...]] = {
    'asrc_controller': CONTROLLER,
    'asrc_simulator': SIMULATOR,
}

_CONFIGS = {'asrc_controller': ControllerConfig, 'asrc_simulator': SimulatorConfig}


def defaults(node: str) -> dict[str, Any]:
    """Name -> default of every parameter of ``node``."""
    return {spec.name: spec.default for spec in NODES[node]}


def validate(node: str, values: dict[str, Any]):
    """
    Return the validated configuration of ``node`` from its flat values.

    A ControllerConfig or a SimulatorConfig; ParameterError if any value is out of its range or
    breaks a precondition.

    The one check of a parameter set, at start-up and live, in the nodes and in asrc_run.
    """
    return _CONFIGS[node].from_values(values)
