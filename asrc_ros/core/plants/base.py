"""
The plants: what every simulated Euler-Lagrange system offers the loop, and where they are.

A :class:`Plant` is as small as python-control's systems: degrees of freedom and joint names,
``measure()`` (what its encoders read), ``step(tau, dt)`` (the command held for ``dt``), its
own signals by name, its parameters as a validated dataclass. The headless loop, the
simulator node, the recorder and the analysis use only this, so a new plant adds columns to
the records without touching them.

- ``pioneer3``: the paper's wheeled robot, :class:`asrc_ros.core.plants.pioneer3.Pioneer3` (C = 0).
- ``arm2``: a planar two-link arm, :class:`asrc_ros.core.plants.arm2.Arm2` (C != 0, gravity).
- ``pioneer3_mujoco``, ``arm2_mujoco``: the same two in MuJoCo (contact physics; the wheels in
  frictional contact with a floor), :mod:`asrc_ros.core.plants.mujoco`; ``mujoco`` is
  imported when one is built, not before.

A plant describes itself: ``MOBILE`` (a mobile base, :class:`MobileBase`: odometry, ground
truth and the paper's E_p) and ``METRIC`` (the tracking metric of its runs), so the nodes,
the analysis and the sweeps ask the plant, never its name or type.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence, runtime_checkable

from .arm2 import Arm2, Arm2Params
from ..params.errors import ParameterError
from .mujoco import Arm2Mujoco, Arm2MujocoParams, Pioneer3Mujoco, Pioneer3MujocoParams
from .odometry import Pose
from .pioneer3 import Pioneer3, PlantParams

__all__ = ['Plant', 'MobileBase', 'PLANTS', 'plant_params', 'make_plant', 'plant_kind',
           'plant_class', 'is_mobile']


@runtime_checkable
class Plant(Protocol):
    """A simulated plant, as the loop drives it."""

    kind: str
    MOBILE: bool                     # a mobile base (MobileBase): odometry, truth, E_p
    METRIC: str                      # the tracking metric of its runs ('rms_ep_m' ...)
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


@runtime_checkable
class MobileBase(Plant, Protocol):
    """
    A differential-drive base (``MOBILE``): what odometry, ground truth and E_p read.

    Its parameters have ``wheel_radius``, ``track_width`` and ``cm_offset`` too (the metrics
    read them from the parameters alone, as a recorded run has no plant).
    """

    wheel_radius: float              # r_w [m]
    track_width: float               # b [m]
    cm_offset: float                 # d [m], the reference point ahead of the axle
    w: list[float]                   # true wheel rates [rad/s]

    @property
    def pose(self) -> Pose: ...      # ground truth of the reference point


#: kind -> (its parameter dataclass, its class)
PLANTS: dict[str, tuple[type, type]] = {
    cls.kind: (p_cls, cls) for p_cls, cls in ((PlantParams, Pioneer3), (Arm2Params, Arm2),
                                              (Pioneer3MujocoParams, Pioneer3Mujoco),
                                              (Arm2MujocoParams, Arm2Mujoco))}
#: the plant a simulator without a ``plant`` parameter simulates: the paper's robot
DEFAULT_PLANT = Pioneer3.kind


def plant_kind(values: dict) -> str:
    """Return the plant a simulator's parameters name (``plant``, default ``pioneer3``)."""
    kind = values.get('plant', DEFAULT_PLANT)
    if kind not in PLANTS:
        raise ParameterError('plant', kind, f'must be one of {sorted(PLANTS)}')
    return kind


def plant_params(values: dict):
    """Return the validated parameters of the plant a simulator's parameters name."""
    return PLANTS[plant_kind(values)][0].from_values(values)


def make_plant(params) -> Plant:
    """Return the plant of validated parameters ``params``, or a kind's defaults (its name)."""
    if isinstance(params, str):
        kind = plant_kind({'plant': params})
        return PLANTS[kind][1](PLANTS[kind][0]())
    return plant_class(params)(params)


def plant_class(params) -> type:
    """Return the plant class that takes validated parameters ``params`` (their exact type)."""
    for p_cls, cls in PLANTS.values():
        if type(params) is p_cls:
            return cls
    raise TypeError(f'no plant takes {type(params).__name__}')


def is_mobile(params) -> bool:
    """Whether the plant of parameters ``params`` is a mobile base (``MOBILE``; None: no)."""
    cls = next((cls for p_cls, cls in PLANTS.values() if type(params) is p_cls), None)
    return cls is not None and cls.MOBILE
