"""Helpers shared by the ROS 2 nodes: parameters from the schema, time, spinning."""

from __future__ import annotations

import math
import sys
from typing import Any, Callable, Sequence

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..core.sampling import stamp_to_sec  # noqa: F401 - re-exported for the nodes
from ..core.schema import ParamSpec

__all__ = ['declare_schema', 'schema_values', 'stamp_to_sec', 'sec_to_stamp', 'spin_node',
           'reject', 'accept', 'check_spec_value', 'merge_parameters', 'parameter_value',
           'HISTORY_QOS']


#: QoS of the recorded, non-control topics (controller state, odometry): reliable and
#: transient-local with 1000 samples, so a reader that matches a moment late (a recorder)
#: still gets the first samples; volatile readers (Foxglove, PlotJuggler) connect as usual.
HISTORY_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def declare_schema(node: Node, specs: Sequence[ParamSpec]) -> None:
    """Declare every parameter of ``specs`` with its default and a descriptor."""
    for spec in specs:
        extra = f"one of {list(spec.choices)}" if spec.choices else ''
        node.declare_parameter(spec.name, spec.default, ParameterDescriptor(
            description=spec.description, read_only=spec.read_only,
            additional_constraints=extra))


def schema_values(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Name -> current value of every schema parameter (arrays as lists)."""
    out = {}
    for spec in specs:
        value = node.get_parameter(spec.name).value
        out[spec.name] = list(value) if isinstance(value, (list, tuple)) or \
            type(value).__name__ == 'array' else value
    return out


def check_spec_value(spec: ParamSpec, value: Any) -> str | None:
    """A reason if ``value`` breaks what every parameter of this kind needs, else None."""
    if spec.kind == 'double' and isinstance(value, float) and not math.isfinite(value):
        return f'{spec.name} = {value}: must be finite'
    if spec.kind == 'double_array':
        bad = [v for v in value if not math.isfinite(v)]
        if bad:
            return f'{spec.name} = {list(value)}: every entry must be finite'
        if not len(value):
            return f'{spec.name} = []: must not be empty'
    if spec.choices and value not in spec.choices:
        return f'{spec.name} = {value!r}: must be one of {list(spec.choices)}'
    return None


def merge_parameters(specs: dict[str, ParamSpec], values: dict[str, Any],
                     params) -> tuple[dict[str, Any], str | None]:
    """
    The node's values with a proposed change applied, or the reason it breaks a parameter.

    Only names in ``specs`` are merged (``use_sim_time`` and the like pass through).
    """
    candidate = dict(values)
    for param in params:
        spec = specs.get(param.name)
        if spec is None:
            continue
        value = parameter_value(param)
        reason = check_spec_value(spec, value)
        if reason:
            return candidate, reason
        candidate[param.name] = value
    return candidate, None


def reject(reason: str) -> SetParametersResult:
    """A refused parameter change with its reason."""
    return SetParametersResult(successful=False, reason=reason)


def accept() -> SetParametersResult:
    """An accepted parameter change."""
    return SetParametersResult(successful=True)


def sec_to_stamp(t: float, msg) -> None:
    """Write ``t`` seconds into the builtin_interfaces/Time ``msg``."""
    ns = int(round(t * 1e9))
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)


def spin_node(name: str, factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """
    The Jazzy ``main()`` shape: init, spin until SIGINT/SIGTERM, clean up.

    Besides the ROS arguments, a node takes ``--executor single|events``: rclpy's
    SingleThreadedExecutor (default) or the experimental EventsExecutor (lower latency).
    """
    import argparse

    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else args)
    ap = argparse.ArgumentParser(prog=name, description=f'the {name} node of asrc_ros; ROS '
                                 'arguments go after --ros-args')
    ap.add_argument('--executor', choices=('single', 'events'), default='single')
    opts = ap.parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    try:
        try:
            node = factory()
        except (ValueError, RuntimeError) as exc:
            # a bad parameter at start-up: one line, not a traceback
            print(f'{name}: error: {exc}', file=sys.stderr)
            return 2
        if opts.executor == 'events':
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor()
        else:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor()
        executor.add_node(node)
        # spin_once in a loop, not spin(): the EventsExecutor's spin() does not return when
        # SIGINT/SIGTERM shut the context down
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except (KeyboardInterrupt, ExternalShutdownException):
                break
            except Exception:
                if rclpy.ok():
                    raise
                break                       # the context went down under us: a normal stop
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def parameter_value(param: Parameter) -> Any:
    """A Parameter's value, arrays as lists."""
    value = param.value
    if isinstance(value, tuple) or type(value).__name__ == 'array':
        return list(value)
    return value
