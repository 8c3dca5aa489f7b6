"""
The robot as URDF, built from a plant's parameters: what ``robot_description`` carries.

One URDF per plant kind, from the values its MJCF is built from
(:func:`~asrc_ros.core.plants.mujoco.pioneer3_mjcf`,
:func:`~asrc_ros.core.plants.mujoco.arm2_mjcf`): each link's mass, centre of mass and inertia
are the MuJoCo model's body's, the joints are the plant's ``joints``. The analytic plants get
the URDF of their MuJoCo twin with the same values (``pioneer3``: the wheels' mass and caster
layout at ``pioneer3_mujoco``'s defaults; a profile that split cannot take puts the whole
robot in ``base_link`` and leaves the wheels without mass). Visuals are boxes, cylinders and
spheres; the MJCF has no shapes but the contacts, so the chassis box spans the casters up to
the deck, wheels are :data:`WHEEL_WIDTH` wide, the arm's links :data:`LINK_RADIUS` thick.

The frames (the live view's transforms name them):

- a mobile base: ``base_link``, the chassis, origin at the axle midpoint (``wheel_radius``
  above the floor), x forward, z up; ``right_wheel`` and ``left_wheel`` on continuous joints
  named by ``joints`` (right, left), axis y, at y = -+ ``track_width`` / 2; the casters, fixed
  links ``caster`` (behind the axle) and ``front_caster`` (ahead; a second on a side gets
  ``_2`` ...);
- the arm: ``base_link`` at the shoulder, the arm in its x-z plane, z up; ``link_1`` and
  ``link_2`` on continuous joints (revolute without limits: the plant has none) named by
  ``joints``, axis -y, so that ``q_1`` is measured from the downward vertical and ``q_2``
  relative to link 1 (:func:`~asrc_ros.core.plants.arm2.tip_of`'s ``(x, y)`` is the tip's ``(x,
  z)``); ``tip`` fixed at ``l2`` along link 2, where the payload is held.

``robot_urdf(params, mujoco=True)`` adds MuJoCo's compiler hints (keep every link and visual,
masses from the inertials alone), so ``mujoco.MjModel.from_xml_string`` builds the same bodies.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import fields
from typing import Sequence

from .arm2 import Arm2Params
from ..params.errors import ParameterError
from .mujoco import (DECK_HEIGHT, Arm2MujocoParams, Pioneer3MujocoParams, _chassis,
                     _f)
from .pioneer3 import PlantParams

__all__ = ['robot_urdf', 'WHEEL_WIDTH', 'LINK_RADIUS']

#: the drawn width of a drive wheel [m] (the MJCF's wheel is a contact sphere)
WHEEL_WIDTH = 0.05
#: the drawn radius of the arm's links [m]
LINK_RADIUS = 0.02

_COLOURS = {'chassis': '0.75 0.1 0.1 1', 'wheel': '0.1 0.1 0.1 1', 'caster': '0.5 0.5 0.5 1',
            'link': '0.9 0.6 0.1 1', 'joint': '0.3 0.3 0.3 1'}


def robot_urdf(params, mujoco: bool = False) -> str:
    """
    Return the URDF of the plant of validated parameters ``params``.

    Parameters
    ----------
    params
        A plant's parameter dataclass (:data:`asrc_ros.core.plants.base.PLANTS`).
    mujoco
        Add MuJoCo's compiler hints (``discardvisual="false" fusestatic="false"
        inertiafromgeom="false"``), for ``mujoco.MjModel.from_xml_string``.

    Returns
    -------
    str
        The URDF document.
    """
    if isinstance(params, Pioneer3MujocoParams):
        robot = _wheeled('pioneer3_mujoco', params)
    elif isinstance(params, PlantParams):
        robot = _wheeled('pioneer3', _as_mujoco(params), params)
    elif isinstance(params, (Arm2Params, Arm2MujocoParams)):
        robot = _arm('arm2_mujoco' if isinstance(params, Arm2MujocoParams) else 'arm2', params)
    else:
        raise TypeError(f'no URDF for {type(params).__name__}')
    if mujoco:
        ext = ET.SubElement(robot, 'mujoco')
        ET.SubElement(ext, 'compiler', discardvisual='false', fusestatic='false',
                      inertiafromgeom='false')
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'


def _as_mujoco(p: PlantParams) -> Pioneer3MujocoParams | None:
    """Return ``pioneer3_mujoco``'s parameters with ``p``'s values; None if they do not fit."""
    shared = {f.name: getattr(p, f.name) for f in fields(Pioneer3MujocoParams)
              if hasattr(p, f.name)}
    try:
        return Pioneer3MujocoParams(**shared)
    except ParameterError:
        return None


def _xyz(*v: float) -> str:
    return ' '.join(_f(x) for x in v)


def _robot(name: str, materials: Sequence[str]) -> ET.Element:
    robot = ET.Element('robot', name=name)
    for material in materials:
        ET.SubElement(ET.SubElement(robot, 'material', name=material), 'color',
                      rgba=_COLOURS[material])
    return robot


def _link(robot: ET.Element, name: str, inertial=None, visual=None) -> ET.Element:
    """
    Add a link to ``robot``.

    ``inertial``: ``(mass, CM (x, y, z), (ixx, iyy, izz))``; ``visual``: ``(shape, its
    attributes, (x, y, z), (roll, pitch, yaw), material)``.
    """
    link = ET.SubElement(robot, 'link', name=name)
    if inertial is not None:
        mass, com, (ixx, iyy, izz) = inertial
        el = ET.SubElement(link, 'inertial')
        ET.SubElement(el, 'origin', xyz=_xyz(*com), rpy='0 0 0')
        ET.SubElement(el, 'mass', value=_f(mass))
        ET.SubElement(el, 'inertia', ixx=_f(ixx), ixy='0', ixz='0', iyy=_f(iyy), iyz='0',
                      izz=_f(izz))
    if visual is not None:
        shape, size, xyz, rpy, material = visual
        el = ET.SubElement(link, 'visual')
        ET.SubElement(el, 'origin', xyz=_xyz(*xyz), rpy=_xyz(*rpy))
        ET.SubElement(ET.SubElement(el, 'geometry'), shape,
                      **{k: (v if isinstance(v, str) else _f(v)) for k, v in size.items()})
        ET.SubElement(el, 'material', name=material)
    return link


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str,
           xyz: Sequence[float], axis: Sequence[float] | None = None) -> ET.Element:
    joint = ET.SubElement(robot, 'joint', name=name, type=kind)
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link=child)
    ET.SubElement(joint, 'origin', xyz=_xyz(*xyz), rpy='0 0 0')
    if axis is not None:
        ET.SubElement(joint, 'axis', xyz=_xyz(*axis))
    return joint


def _caster_names(positions: Sequence[float]) -> list[str]:
    """``caster`` behind the axle, ``front_caster`` ahead; the second on a side ``..._2``."""
    seen = {'caster': 0, 'front_caster': 0}
    names = []
    for x in positions:
        base = 'front_caster' if x > 0.0 else 'caster'
        seen[base] += 1
        names.append(base if seen[base] == 1 else f'{base}_{seen[base]}')
    return names


def _wheeled(name: str, p: Pioneer3MujocoParams | None,
             analytic: PlantParams | None = None) -> ET.Element:
    """Return the differential-drive robot (``p`` None: ``analytic``'s, the wheels massless)."""
    if p is not None:
        r, b, joints = p.wheel_radius, p.track_width, p.joints
        m_c, x_c, i_t, j_c = _chassis(p)
        chassis = (m_c, (x_c, 0.0, 0.05), (j_c, j_c, j_c))
        wheel = (p.wheel_mass, (0.0, 0.0, 0.0), (i_t, p.wheel_spin_inertia, i_t))
        casters, rc = p.caster_positions, p.caster_radius
    else:
        a, d = analytic, Pioneer3MujocoParams()
        r, b, joints = a.wheel_radius, a.track_width, a.joints
        chassis = (a.base_mass, (a.cm_offset, 0.0, 0.05), (a.base_inertia,) * 3)
        wheel = None
        casters, rc = d.caster_positions, min(d.caster_radius, a.wheel_radius)
    robot = _robot(name, ('chassis', 'wheel', 'caster'))
    front = max(casters, default=r - rc) + rc
    back = min(casters, default=rc - r) - rc
    bottom = 2.0 * rc - r                                 # the casters' top
    box = {'size': _xyz(front - back, max(b - WHEEL_WIDTH, 0.5 * b), DECK_HEIGHT - bottom)}
    _link(robot, 'base_link', chassis,
          ('box', box, (0.5 * (front + back), 0.0, 0.5 * (DECK_HEIGHT + bottom)), (0, 0, 0),
           'chassis'))
    for joint, side, y in ((joints[0], 'right', -0.5 * b), (joints[1], 'left', 0.5 * b)):
        _link(robot, f'{side}_wheel', wheel,
              ('cylinder', {'radius': r, 'length': WHEEL_WIDTH}, (0, 0, 0),
               (0.5 * math.pi, 0.0, 0.0), 'wheel'))
        _joint(robot, joint, 'continuous', 'base_link', f'{side}_wheel', (0.0, y, 0.0),
               (0, 1, 0))
    for caster, x in zip(_caster_names(casters), casters):
        _link(robot, caster, None, ('sphere', {'radius': rc}, (0, 0, 0), (0, 0, 0), 'caster'))
        _joint(robot, f'{caster}_joint', 'fixed', 'base_link', caster, (x, 0.0, rc - r))
    return robot


def _arm(name: str, p: Arm2Params | Arm2MujocoParams) -> ET.Element:
    """Return the two-link arm: ``arm2_mjcf``'s bodies as ``link_1``, ``link_2``, ``tip``."""
    robot = _robot(name, ('link', 'joint'))
    (l1, l2), (m1, m2) = p.link_lengths, p.link_masses
    (lc1, lc2), (i1, i2) = p.com_distances, p.link_inertias
    side = 3.0 * LINK_RADIUS
    _link(robot, 'base_link', None,
          ('box', {'size': _xyz(side, side, side)}, (0, 0, 0), (0, 0, 0), 'joint'))
    parent, origin = 'base_link', 0.0
    for k, (joint, length, m, lc, i) in enumerate(zip(p.joints, (l1, l2), (m1, m2), (lc1, lc2),
                                                      (i1, i2)), start=1):
        link = f'link_{k}'
        _link(robot, link, (m, (0.0, 0.0, -lc), (i, i, i)),
              ('cylinder', {'radius': LINK_RADIUS, 'length': length}, (0, 0, -0.5 * length),
               (0, 0, 0), 'link'))
        _joint(robot, joint, 'continuous', parent, link, (0.0, 0.0, origin), (0, -1, 0))
        parent, origin = link, -length
    _link(robot, 'tip', None,
          ('sphere', {'radius': 1.5 * LINK_RADIUS}, (0, 0, 0), (0, 0, 0), 'joint'))
    _joint(robot, 'tip_joint', 'fixed', 'link_2', 'tip', (0.0, 0.0, -l2))
    return robot
