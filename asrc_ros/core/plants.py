"""
The plants: what every simulated Euler-Lagrange system offers the loop, and where they are.

A :class:`Plant` is as small as python-control's systems: degrees of freedom and joint names,
``measure()`` (what its encoders read), ``step(tau, dt)`` (the command held for ``dt``), its
own signals by name, its parameters as a validated dataclass. The headless loop, the
simulator node, the recorder and the analysis use only this, so a new plant adds columns to
the records without touching them.

- ``pioneer3``: the paper's wheeled robot, :class:`asrc_ros.core.plant.Pioneer3` (C = 0).
- ``arm2``: a planar two-link arm, :class:`asrc_ros.core.arm.Arm2` (C != 0, gravity).
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence, runtime_checkable

from .arm import Arm2, Arm2Params
from .errors import ParameterError
from .plant import Pioneer3, PlantParams

__all__ = ['Plant', 'PLANTS', 'plant_params', 'make_plant', 'plant_kind']


@runtime_checkable
class Plant(Protocol):
    """A simulated plant, as the loop drives it."""

    kind: str
    labels: tuple[str, ...]          # the suffixes of its per-joint signals ('r', 'l')
    SIGNALS: tuple[str, ...]         # the names of signals()
    params: Any
    t: float
    saturated: bool                  # the last step's command was beyond the motors' limit
    tau_applied: list[float]         # the torques the last step applied [N m]

    @property
    def joints(self) -> tuple[str, ...]: ...

    def measure(self) -> tuple[tuple[float, ...], tuple[float, ...]]: ...

    def step(self, tau: Sequence[float], dt: float) -> None: ...

    def signals(self) -> list[float]: ...

    def payload(self) -> tuple[bool, float, float]: ...

    def reset(self) -> None: ...

    def set_params(self, params) -> None: ...


#: kind -> (its parameter dataclass, its class)
PLANTS: dict[str, tuple[type, type]] = {'pioneer3': (PlantParams, Pioneer3),
                                        'arm2': (Arm2Params, Arm2)}


def plant_kind(values: dict) -> str:
    """Return the plant a simulator's parameters name (``plant``, default ``pioneer3``)."""
    kind = values.get('plant', 'pioneer3')
    if kind not in PLANTS:
        raise ParameterError('plant', kind, f'must be one of {sorted(PLANTS)}')
    return kind


def plant_params(values: dict):
    """Return the validated parameters of the plant a simulator's parameters name."""
    return PLANTS[plant_kind(values)][0].from_values(values)


def make_plant(params) -> Plant:
    """Return the plant of validated parameters ``params``, or a kind's defaults (``'arm2'``)."""
    if isinstance(params, str):
        kind = plant_kind({'plant': params})
        return PLANTS[kind][1](PLANTS[kind][0]())
    for p_cls, cls in PLANTS.values():
        if isinstance(params, p_cls):
            return cls(params)
    raise TypeError(f'no plant takes {type(params).__name__}')
