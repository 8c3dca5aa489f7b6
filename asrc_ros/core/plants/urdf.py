"""
URDF builders from a plant's values: what ``robot_description`` carries.

Each plant builds its URDF (its class's ``urdf``) from the values its MJCF is built from, with
these: each link's mass, centre of mass and inertia are the MuJoCo model's body's, the joints
are the plant's ``joints``. Visuals are boxes, cylinders and spheres; the MJCF has no shapes
but the contacts, so a chassis box spans the casters up to the deck, wheels are
:data:`WHEEL_WIDTH` wide, an arm's links :data:`LINK_RADIUS` thick.

The frames (the live view's transforms name them):

- a mobile base (:func:`wheeled`): ``base_link``, the chassis, origin at the axle midpoint
  (``wheel_radius`` above the floor), x forward, z up; ``right_wheel`` and ``left_wheel`` on
  continuous joints named by ``joints`` (right, left), axis y, at y = -+ ``track_width`` / 2;
  the casters, fixed links ``caster`` (behind the axle) and ``front_caster`` (ahead; a second
  on a side gets ``_2`` ...);
- a planar arm (:func:`planar_arm`): ``base_link`` at the shoulder, the arm in its x-z plane,
  z up; ``link_1``, ``link_2`` ... on continuous joints (revolute without limits: the plants
  have none) named by ``joints``, axis -y, so that ``q_1`` is measured from the downward
  vertical and each next angle relative to the link before (a plant's ``tip_of``'s ``(x, y)``
  is the tip's ``(x, z)``); ``tip`` fixed at the last link's length along it, where the
  payload is held.

:func:`document` with ``mujoco`` adds MuJoCo's compiler hints (keep every link and visual,
masses from the inertials alone), so ``mujoco.MjModel.from_xml_string`` builds the same bodies.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Sequence

__all__ = ['document', 'wheeled', 'planar_arm', 'WHEEL_WIDTH', 'LINK_RADIUS']

#: the drawn width of a drive wheel [m] (the MJCF's wheel is a contact sphere)
WHEEL_WIDTH = 0.05
#: the drawn radius of an arm's links [m]
LINK_RADIUS = 0.02

_COLOURS = {'chassis': '0.75 0.1 0.1 1', 'wheel': '0.1 0.1 0.1 1', 'caster': '0.5 0.5 0.5 1',
            'link': '0.9 0.6 0.1 1', 'joint': '0.3 0.3 0.3 1'}


def _f(x: float) -> str:
    return f'{x:.17g}'


def document(robot: ET.Element, mujoco: bool = False) -> str:
    """Return the URDF text of ``robot`` (``mujoco``: with MuJoCo's compiler hints)."""
    if mujoco:
        ext = ET.SubElement(robot, 'mujoco')
        ET.SubElement(ext, 'compiler', discardvisual='false', fusestatic='false',
                      inertiafromgeom='false')
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'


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


def wheeled(name: str, joints: Sequence[str], r: float, b: float, chassis, wheel,
            casters: Sequence[float], rc: float, deck_height: float) -> ET.Element:
    """
    Return a differential-drive robot (see the module docstring).

    ``chassis`` and ``wheel`` are inertials ``(mass, CM, diagonal inertia)`` (``wheel`` None:
    massless wheels); ``casters`` are the ball casters' positions ahead of the axle, ``rc``
    their radius; the chassis box reaches up to ``deck_height`` above the axle.
    """
    robot = _robot(name, ('chassis', 'wheel', 'caster'))
    front = max(casters, default=r - rc) + rc
    back = min(casters, default=rc - r) - rc
    bottom = 2.0 * rc - r                                 # the casters' top
    box = {'size': _xyz(front - back, max(b - WHEEL_WIDTH, 0.5 * b), deck_height - bottom)}
    _link(robot, 'base_link', chassis,
          ('box', box, (0.5 * (front + back), 0.0, 0.5 * (deck_height + bottom)), (0, 0, 0),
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


def planar_arm(name: str, joints: Sequence[str], lengths: Sequence[float],
               masses: Sequence[float], coms: Sequence[float],
               inertias: Sequence[float]) -> ET.Element:
    """
    Return a planar arm of as many links as ``joints`` (see the module docstring).

    Link ``k``: its length, mass, centre of mass (from its joint, along it) and inertia about
    that centre (the same about every axis: the MJCF's).
    """
    robot = _robot(name, ('link', 'joint'))
    side = 3.0 * LINK_RADIUS
    _link(robot, 'base_link', None,
          ('box', {'size': _xyz(side, side, side)}, (0, 0, 0), (0, 0, 0), 'joint'))
    parent, origin = 'base_link', 0.0
    for k, (joint, length, m, lc, i) in enumerate(zip(joints, lengths, masses, coms, inertias),
                                                  start=1):
        link = f'link_{k}'
        _link(robot, link, (m, (0.0, 0.0, -lc), (i, i, i)),
              ('cylinder', {'radius': LINK_RADIUS, 'length': length}, (0, 0, -0.5 * length),
               (0, 0, 0), 'link'))
        _joint(robot, joint, 'continuous', parent, link, (0.0, 0.0, origin), (0, -1, 0))
        parent, origin = link, -length
    _link(robot, 'tip', None,
          ('sphere', {'radius': 1.5 * LINK_RADIUS}, (0, 0, 0), (0, 0, 0), 'joint'))
    _joint(robot, 'tip_joint', 'fixed', parent, 'tip', (0.0, 0.0, -lengths[-1]))
    return robot
