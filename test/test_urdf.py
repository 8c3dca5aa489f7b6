"""robot_description: each plant's URDF against its MJCF in MuJoCo, and the simulator's topic."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from asrc_ros.core.plants.arm2 import Arm2Params, tip_of
from asrc_ros.core.plants.arm2_mujoco import Arm2MujocoParams
from asrc_ros.core.plants.base import PLANTS, plant_class, robot_urdf
from asrc_ros.core.plants.pioneer3 import PlantParams
from asrc_ros.core.plants.pioneer3_mujoco import Pioneer3MujocoParams

mujoco = pytest.importorskip('mujoco')

#: the URDF's links by the MJCF's bodies (the MJCF's payload body of the robot has no link)
WHEELED = {'chassis': 'base_link', 'wheel_right': 'right_wheel', 'wheel_left': 'left_wheel'}
#: a profile other than the defaults, for each parameter class (a plant with none: its defaults)
OTHER = {PlantParams: dict(cm_offset=0.05, base_mass=12.0, base_inertia=0.4),
         Pioneer3MujocoParams: dict(cm_offset=-0.03, base_mass=11.0, wheel_mass=0.7,
                                    wheel_spin_inertia=0.003, caster_positions=(-0.22,)),
         Arm2Params: dict(link_masses=(3.0, 1.5), com_distances=(0.12, 0.05),
                          link_inertias=(0.05, 0.02)),
         Arm2MujocoParams: dict(link_masses=(4.0, 2.5), link_lengths=(0.3, 0.2))}


def mjcf_of(params) -> tuple[str, dict[str, str]]:
    """The MJCF of a plant of ``params`` (its MuJoCo twin's, with its values, if it has none)."""
    cls = plant_class(params)
    text = cls.mjcf(params)
    if not text:
        twin_params, twin = PLANTS[f'{cls.kind}_mujoco']
        shared = {f: getattr(params, f) for f in twin_params.__dataclass_fields__
                  if hasattr(params, f)}
        text = twin.mjcf(twin_params(**shared))
    if cls.MOBILE:
        return text, WHEELED
    n = len(params.joints)
    return text, {**{f'link{k}': f'link_{k}' for k in range(1, n + 1)}, 'payload': 'tip'}


def inertia(model, body: int) -> np.ndarray:
    """The body's inertia tensor about its CM in the body frame (MuJoCo stores it principal)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[body]) @ rot.T


PROFILES = [pytest.param(p_cls(**values), id=f'{kind}-{which}')
            for kind, (p_cls, _) in PLANTS.items()
            for which, values in (('defaults', {}), ('other', OTHER.get(p_cls, {})))]


@pytest.mark.parametrize('params', PROFILES)
def test_the_urdf_has_the_mjcf_bodies_masses_centres_inertias_and_joints(params):
    urdf = mujoco.MjModel.from_xml_string(robot_urdf(params, mujoco=True))
    mjcf_text, bodies = mjcf_of(params)
    mjcf = mujoco.MjModel.from_xml_string(mjcf_text)
    for body, link in bodies.items():
        a, b = mjcf.body(body).id, urdf.body(link).id
        assert urdf.body_mass[b] == pytest.approx(mjcf.body_mass[a], abs=1e-9), link
        if mjcf.body_mass[a] > 0.0:                     # a massless body has no centre
            np.testing.assert_allclose(urdf.body_ipos[b], mjcf.body_ipos[a], atol=1e-9, rtol=0)
        np.testing.assert_allclose(inertia(urdf, b), inertia(mjcf, a), atol=1e-9, rtol=0)
        if mjcf.body_parentid[a] != 0:                  # where it sits on its parent
            np.testing.assert_allclose(urdf.body_pos[b], mjcf.body_pos[a], atol=1e-12, rtol=0)
    assert urdf.body_mass.sum() == pytest.approx(mjcf.body_mass.sum(), abs=1e-9)
    # the joints: the plant's names, hinges about the MJCF's axes, unlimited as they are
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    mj_hinges = [j for j in range(mjcf.njnt) if mjcf.jnt_type[j] == hinge]
    assert [urdf.joint(j).name for j in range(urdf.njnt)] == list(params.joints)
    assert list(urdf.jnt_type) == [hinge] * len(params.joints)
    np.testing.assert_array_equal(urdf.jnt_axis, mjcf.jnt_axis[mj_hinges])
    assert not urdf.jnt_limited.any() and not mjcf.jnt_limited[mj_hinges].any()


@pytest.mark.parametrize('params', [PlantParams(), Pioneer3MujocoParams(),
                                    Arm2Params(joints=('q1', 'q2'))], ids=str)
def test_the_links_and_joints_carry_the_live_views_names(params):
    robot = ET.fromstring(robot_urdf(params))
    links = [link.get('name') for link in robot.iter('link')]
    joints = {j.get('name'): (j.get('type'), j.find('parent').get('link'),
                              j.find('child').get('link')) for j in robot.iter('joint')}
    if isinstance(params, Arm2Params):
        assert links == ['base_link', 'link_1', 'link_2', 'tip']
        assert joints == {'q1': ('continuous', 'base_link', 'link_1'),
                          'q2': ('continuous', 'link_1', 'link_2'),
                          'tip_joint': ('fixed', 'link_2', 'tip')}
        return
    assert links == ['base_link', 'right_wheel', 'left_wheel', 'caster', 'front_caster']
    assert joints == {'right_wheel_joint': ('continuous', 'base_link', 'right_wheel'),
                      'left_wheel_joint': ('continuous', 'base_link', 'left_wheel'),
                      'caster_joint': ('fixed', 'base_link', 'caster'),
                      'front_caster_joint': ('fixed', 'base_link', 'front_caster')}
    right = next(j for j in robot.iter('joint') if j.get('name') == 'right_wheel_joint')
    assert right.find('origin').get('xyz') == '0 -0.1905 0'        # y = -b / 2: the right
    for visual in robot.iter('visual'):                            # every link is drawn
        assert visual.find('geometry')[0].tag in ('box', 'cylinder', 'sphere')


@pytest.mark.parametrize('params', [Arm2Params(), Arm2MujocoParams(link_lengths=(0.4, 0.15))],
                         ids=['arm2', 'arm2_mujoco'])
def test_the_arms_tip_in_the_urdf_is_tip_of_at_any_angles(params):
    model = mujoco.MjModel.from_xml_string(robot_urdf(params, mujoco=True))
    data = mujoco.MjData(model)
    tip = model.body('tip').id
    rng = np.random.default_rng(3)
    for q in [(0.0, 0.0), (math.pi / 2, 0.0), (0.3, -1.2), *rng.uniform(-4, 4, (5, 2))]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        x, y = tip_of(params.link_lengths, q)
        np.testing.assert_allclose(data.xpos[tip], (x, 0.0, y), atol=1e-12, rtol=0)


def test_pioneer3s_urdf_has_its_mass_properties_and_an_unsplittable_profile_builds():
    p = PlantParams(cm_offset=0.04, base_mass=10.0, base_inertia=0.3)
    model = mujoco.MjModel.from_xml_string(robot_urdf(p, mujoco=True))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    base = model.body('base_link').id
    assert data.subtree_com[base] == pytest.approx((p.cm_offset, 0.0, data.subtree_com[base][2]))
    yaw = sum(inertia(model, b)[2, 2] + model.body_mass[b] *
              ((data.xipos[b][0] - p.cm_offset) ** 2 + data.xipos[b][1] ** 2)
              for b in range(1, model.nbody))
    assert model.body_mass.sum() == pytest.approx(p.base_mass, abs=1e-12)
    assert yaw == pytest.approx(p.base_inertia, abs=1e-12)        # about the CM, as pioneer3's
    # a CM 0.25 m ahead is pioneer3's, beyond pioneer3_mujoco's range: all in the chassis
    far = PlantParams(cm_offset=0.25)
    robot = ET.fromstring(robot_urdf(far))
    masses = {link.get('name'): link.find('inertial') for link in robot.iter('link')}
    assert float(masses['base_link'].find('mass').get('value')) == far.base_mass
    assert masses['base_link'].find('origin').get('xyz').startswith('0.25 ')
    assert masses['right_wheel'] is None and masses['left_wheel'] is None


def test_a_running_simulator_latches_its_urdf_and_sends_it_again_when_it_changes(ros):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    ros.launch('asrc_ros.nodes.simulator')
    got: list[str] = []
    # a reader that joins after the publishing, as robot_state_publisher's readers do
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros.node.create_subscription(String, 'robot_description', lambda m: got.append(m.data),
                                 latched)
    ros.spin_until(lambda: got, 20.0, 'robot_description')
    assert got == [robot_urdf(PlantParams())]
    assert ET.fromstring(got[0]).get('name') == 'pioneer3'
    client = AsyncParameterClient(ros.node, 'asrc_simulator')
    ros.spin_until(client.services_are_ready, 10.0, 'the simulator')
    for name, value in (('pioneer3.viscous_friction', 0.03), ('pioneer3.base_mass', 10.0)):
        result = ros.call(lambda: client.set_parameters([Parameter(name, value=value)]))
        assert result.results[0].successful, result
    ros.spin_until(lambda: len(got) >= 2, 10.0, 'the changed robot_description')
    # friction is not in the model: one message more, for the mass (the writer keeps order)
    assert got[1:] == [robot_urdf(replace(PlantParams(), viscous_friction=0.03,
                                          base_mass=10.0))]
    base = ET.fromstring(got[1]).find("link[@name='base_link']/inertial/mass")
    assert float(base.get('value')) == pytest.approx(10.0 - 2 * 0.4)       # less the wheels
