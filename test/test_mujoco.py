"""The MuJoCo plants: their MJCF against the analytic models, the exact reduced model, the loop."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from asrc_ros.core.plants.arm2 import Arm2, Arm2Params
from asrc_ros.core.config.files import load_params
from asrc_ros.core.params.errors import InputError, ParameterError
from asrc_ros.core.loop.experiment import run
from asrc_ros.core.plants.arm2_mujoco import Arm2Mujoco, Arm2MujocoParams
from asrc_ros.core.plants.pioneer3_mujoco import Pioneer3Mujoco, Pioneer3MujocoParams
from asrc_ros.core.plants.pioneer3 import Pioneer3, PlantParams
from asrc_ros.core.plants.base import PlantFault
from asrc_ros.core.plants.pioneer3_model import mass_matrix, mass_properties
from asrc_ros.core.plants.base import (PLANTS, MobileBase, Plant, is_mobile, make_plant,
                                       plant_params)
from asrc_ros.sweep.runner import primary_metric

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def robot():
    return Pioneer3Mujoco()


def _torques(k: int) -> tuple[float, float]:
    """A torque sequence that turns, speeds up and slows down [N m]."""
    t = 0.02 * k
    return 0.25 + 0.1 * math.sin(0.5 * t), 0.2 + 0.05 * math.cos(0.9 * t)


# -- the files, the registry, self-description -----------------------------------------------

@pytest.mark.parametrize('name, cls', [('pioneer3_mujoco', Pioneer3MujocoParams),
                                       ('arm2_mujoco', Arm2MujocoParams)])
def test_profile_files_equal_the_code_defaults(name, cls):
    body = yaml.safe_load((CONFIG / f'{name}.yaml').read_text())['/**/asrc_simulator']
    body = body['ros__parameters']
    assert body['plant'] == name and set(body) <= {'plant', 'rate_hz', name}
    assert set(body[name]) == {f.name for f in fields(cls) if f.metadata.get('spec')}
    assert cls.from_values(load_params([CONFIG / f'{name}.yaml'])['asrc_simulator']) == cls()


def test_the_shared_defaults_are_the_analytic_plants():
    ref, arm = PlantParams(), Arm2Params()
    mine = Pioneer3MujocoParams()
    shared = [f.name for f in fields(mine) if hasattr(ref, f.name)]
    assert len(shared) == 26 and all(getattr(mine, n) == getattr(ref, n) for n in shared)
    assert all(getattr(Arm2MujocoParams(), f.name) == getattr(arm, f.name) for f in fields(arm))


def test_plants_describe_themselves_for_the_nodes_the_metrics_and_sweeps():
    for kind, (p_cls, cls) in PLANTS.items():
        assert cls.kind == kind and cls.METRIC in ('rms_ep_m', 'rms_e_rad')
        assert is_mobile(p_cls()) is cls.MOBILE is (cls.METRIC == 'rms_ep_m')
        assert primary_metric(kind) == cls.METRIC
        plant = make_plant(kind)
        assert isinstance(plant, Plant) and isinstance(plant, MobileBase) is cls.MOBILE
        if cls.MOBILE:
            assert {'wheel_radius', 'track_width', 'cm_offset'} <= {f.name for f in fields(p_cls)}
    assert is_mobile(None) is False
    values = load_params([CONFIG / 'pioneer3_mujoco.yaml', CONFIG / 'asmc.yaml'])
    assert type(plant_params(values['asrc_simulator'])) is Pioneer3MujocoParams


def test_the_core_imports_without_mujoco():
    code = ('import sys; sys.modules["mujoco"] = None\n'
            'from asrc_ros.core.plants.base import make_plant\n'
            'make_plant("pioneer3").step([0.1, 0.1], 0.02)\n'
            'try:\n    make_plant("pioneer3_mujoco")\nexcept ImportError:\n    print("lazy")\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == 'lazy', done.stderr


@pytest.mark.parametrize('cls, kw, name', [
    (Pioneer3MujocoParams, {'wheel_spin_inertia': 0.02}, 'wheel_spin_inertia'),
    (Pioneer3MujocoParams, {'base_mass': 0.7}, 'base_mass'),
    (Pioneer3MujocoParams, {'base_inertia': 0.01}, 'base_inertia'),
    (Pioneer3MujocoParams, {'contact_time_constant': 0.0015}, 'contact_time_constant'),
    (Pioneer3MujocoParams, {'floor_friction': -1.0}, 'floor_friction'),
    (Arm2MujocoParams, {'com_distances': (0.3, 0.02)}, 'com_distances'),
])
def test_bad_parameters_are_one_line_naming_the_value_and_constraint(cls, kw, name):
    with pytest.raises(ParameterError) as err:
        cls(**kw)
    msg = str(err.value)
    assert msg.startswith(f'{name} = ') and 'must' in msg and '\n' not in msg
    group = 'pioneer3_mujoco' if cls is Pioneer3MujocoParams else 'arm2_mujoco'
    with pytest.raises(ParameterError, match=f'^{group}.{name} = '):
        cls.from_values({f'{group}.{k}': v for k, v in kw.items()})


# -- the MJCF is the paper's robot -------------------------------------------------------------

def test_the_mjcf_has_pioneer3s_mass_properties_and_reduces_to_its_m_r(robot):
    import mujoco
    model, data = robot.model, robot.data
    p = PlantParams()
    bodies = [model.body(n).id for n in ('chassis', 'wheel_right', 'wheel_left')]
    mass = sum(model.body_mass[b] for b in bodies)
    com = sum(model.body_mass[b] * data.xipos[b] for b in bodies) / mass
    x0 = data.qpos[0:3]
    assert mass == pytest.approx(p.base_mass, rel=1e-12)
    assert com[0] - x0[0] == pytest.approx(p.cm_offset, abs=1e-5)    # pitched 1e-4 rad
    # S^T M S, S the rolling constraint of eq. (S) at phi = 0, is eq. (new m)'s M_R
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    r, b = p.wheel_radius, p.track_width
    s = np.zeros((model.nv, 2))
    s[0], s[5] = (r / 2, r / 2), (r / b, -r / b)
    s[robot._dadr[0], 0] = s[robot._dadr[1], 1] = 1.0
    m_r = s.T @ full @ s
    mp = mass_properties(p, None)
    k1, k2 = mass_matrix(mp.m, mp.I_bar, p.wheel_inertia, r, b, mp.d)
    np.testing.assert_allclose(m_r, [[k1, k2], [k2, k1]], rtol=1e-5)


def test_the_payload_switches_on_pioneer3s_timer_and_motors_saturate():
    plant, ref = Pioneer3Mujoco(), Pioneer3(PlantParams())
    seen = []
    for k in range(800):                         # 16 s: on at 5 s, off at 10, on at 15
        plant.step((0.2, 0.2), 0.02)
        ref.step((0.2, 0.2), 0.02)
        assert plant.payload()[:2] == pytest.approx(ref.payload()[:2])
        seen.append((plant.payload_on, plant.payload_x))
    assert seen[248] == (False, None) and seen[249] == (True, 0.1)       # on at 5.0 s
    assert seen[499] == (False, None) and seen[749] == (True, -0.12)
    assert plant.signals()[9] == pytest.approx(12.5)
    plant.step((5.0, -0.5), 0.02)
    assert plant.saturated and plant.tau_applied == [3.0, -0.5] and plant.saturated_steps == 1
    with pytest.raises(InputError):
        plant.step((math.nan, 0.0), 0.02)


def test_live_changes_reach_the_model_and_its_shape_stays(robot):
    p = robot.params
    robot.set_params(replace(p, base_mass=10.0, floor_friction=0.5))
    masses = [robot.model.body(n).id for n in ('chassis', 'wheel_right', 'wheel_left')]
    assert sum(robot.model.body_mass[b] for b in masses) == pytest.approx(10.0)
    assert set(robot.model.geom_friction[robot.model.geom_condim == 3, 0]) == {0.5}
    with pytest.raises(ParameterError, match='^wheel_radius = .*cannot change while running'):
        robot.set_params(replace(p, wheel_radius=0.1))
    robot.set_params(p)
    assert sum(robot.model.body_mass[b] for b in masses) == pytest.approx(9.0)


def test_a_torque_sequence_gives_the_same_states_bit_for_bit(robot):
    def states():
        robot.reset()
        for k in range(100):
            robot.step(_torques(k), 0.02)
        return robot.signals() + list(robot.measure()[1])
    first = states()
    assert states() == first and first[0] > 1.0


def test_a_step_that_is_not_finite_is_a_plant_fault_and_the_robot_stays(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)                  # MuJoCo logs its warning to MUJOCO_LOG.TXT
    plant = Pioneer3Mujoco()
    for k in range(10):
        plant.step((0.3, 0.2), 0.02)
    q = plant.q
    monkeypatch.setattr(plant, '_forces', lambda t, u: (math.nan, 0.0))
    with pytest.raises(PlantFault):
        plant.step((0.3, 0.2), 0.02)
    assert plant.q == pytest.approx(q, abs=1e-12) and plant.w == [0.0, 0.0]
    assert plant.faults == 1 and all(map(math.isfinite, plant.signals()[:7]))
    with pytest.raises(PlantFault):              # again: MuJoCo's own reset is no escape
        plant.step((0.3, 0.2), 0.02)
    assert plant.q == pytest.approx(q, abs=1e-12) and plant.faults == 2
    assert 'unstable' in (tmp_path / 'MUJOCO_LOG.TXT').read_text()


# -- arm2 in MuJoCo is arm2 ---------------------------------------------------------------------

def test_the_arm_without_friction_is_arm2_to_the_integrators_accuracy():
    free = dict(viscous_friction=(0.0, 0.0), coulomb_friction=(0.0, 0.0),
                disturbance_amplitude=(0.0, 0.0), payload_first_on=1.0, payload_on_time=1.0)
    arm, mj = Arm2(Arm2Params(**free)), Arm2Mujoco(Arm2MujocoParams(**free))
    for k in range(3000):                       # 3 s at 1 kHz, the payload on at 1 s, off at 2
        t = 1e-3 * k
        tau = (20.0 * math.sin(2.0 * t) + 5.0, 2.0 * math.cos(3.0 * t))
        arm.step(tau, 1e-3)
        mj.step(tau, 1e-3)
        if k == 1500:                           # a live change of the links, on both
            arm.set_params(replace(arm.params, link_masses=(7.0, 2.5)))
            mj.set_params(replace(mj.params, link_masses=(7.0, 2.5), com_distances=(0.1, 0.03)))
            arm.set_params(replace(arm.params, com_distances=(0.1, 0.03)))
    assert abs(arm.q[0]) > 0.3 and abs(arm.q[1]) > 0.3
    np.testing.assert_allclose(mj.q, arm.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mj.w, arm.w, rtol=0, atol=1e-8)
    assert mj.signals()[4:] == pytest.approx(arm.signals()[4:], abs=1e-9)


# -- the exact reduced model -----------------------------------------------------------------

def _drive(plants, n):
    out = [[] for _ in plants]
    for k in range(n):
        tau = _torques(k)
        for plant, rows in zip(plants, out):
            plant.step(tau, 0.02)
            rows.append(plant.w)
    return [np.array(rows) for rows in out]


def test_velocity_coupling_is_the_papers_model_at_d_0_and_conserves_energy():
    p = PlantParams(cm_offset=0.0, payload_mass=0.0, slip_ratio=0.0, slip_per_nm=0.0)
    a, b = _drive([Pioneer3(p), Pioneer3(replace(p, velocity_coupling=True))], 150)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    # C_R is skew-symmetric: without friction, d_s and input, w^T M_R w / 2 stays
    free = PlantParams(viscous_friction=0.0, coulomb_friction=0.0, stribeck_friction=0.0,
                       disturbance_amplitude=(0.0, 0.0), payload_mass=0.0,
                       velocity_coupling=True, cm_offset=0.05)
    plant = Pioneer3(free)
    plant.w = [6.0, 2.0]
    energy = [0.5 * (plant.k1 * (wr * wr + wl * wl) + 2.0 * plant.k2 * wr * wl)
              for wr, wl in [plant.w]]
    for _ in range(100):
        plant.step((0.0, 0.0), 0.02)
    wr, wl = plant.w
    assert abs(wr - 6.0) > 0.1                                   # the coupling acts
    assert 0.5 * (plant.k1 * (wr * wr + wl * wl) + 2.0 * plant.k2 * wr * wl) == \
        pytest.approx(energy[0], rel=1e-9)


def test_the_exact_reduced_model_follows_mujoco_much_closer_than_c_r_0():
    grip = Pioneer3Mujoco(Pioneer3MujocoParams(floor_friction=5.0))
    no_slip = dict(slip_ratio=0.0, slip_per_nm=0.0)
    exact = Pioneer3(PlantParams(velocity_coupling=True, **no_slip))
    paper = Pioneer3(PlantParams(**no_slip))
    w_mj, w_exact, w_paper = _drive([grip, exact, paper], 500)         # 10 s, payload on at 5
    assert max(abs(s) for s in grip.slip) < 0.01
    rms_exact = math.sqrt(np.mean((w_exact - w_mj) ** 2))
    rms_paper = math.sqrt(np.mean((w_paper - w_mj) ** 2))
    # measured 2026-12-21: 0.044 rad/s against 1.05 (a ratio of 0.041)
    assert rms_exact < 0.08 < 0.5 < rms_paper and rms_exact < 0.06 * rms_paper


# -- the loop: headless, lockstep over DDS, sweeps ---------------------------------------------

def test_the_papers_run_on_mujoco_has_the_robots_metrics():
    params = load_params([CONFIG / 'pioneer3_mujoco.yaml', CONFIG / 'asrc1.yaml'])
    result = run(params['asrc_controller'], params['asrc_simulator'], 2.0)
    m = result.metrics
    assert m.plant == 'pioneer3_mujoco' and m.samples == 100 and m.base is not None
    assert 0.0 < m['rms_ep_m'] < 0.2 and 'E_p' in result.derived
    assert make_plant('pioneer3_mujoco').SIGNALS == Pioneer3.SIGNALS


@pytest.mark.parametrize('law', ['asrc1', 'asmc'])
def test_lockstep_over_dds_reproduces_asrc_run_on_mujoco_recorded_and_analysed(
        monkeypatch, tmp_path, law):
    from asrc_ros.analysis.bag import read_run
    from asrc_ros.processes import run_ros
    from rosutil import RosSession
    session = RosSession()
    session.close()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(session.domain))
    params = load_params([CONFIG / 'pioneer3_mujoco.yaml', CONFIG / f'{law}.yaml'])
    bag = tmp_path / law
    ros_result = run_ros(params, 4.0, bag=bag)
    ref = run(params['asrc_controller'], params['asrc_simulator'], 4.0)
    assert len(ros_result.signals['t']) == len(ref.signals['t']) == 200
    recorded = read_run(bag)                     # the bag analyses to the same metrics
    assert recorded.result.metrics.plant == 'pioneer3_mujoco'
    for key in ('rms_ep_m', 'rms_tau', 'samples'):
        assert recorded.result.metrics[key] == pytest.approx(ref.metrics[key], abs=1e-9), key
    for name in (*ref.state_names, 'x_truth', 'y_truth'):
        np.testing.assert_allclose(ros_result.signals[name], ref.signals[name], rtol=0,
                                   atol=1e-9, err_msg=name)
    want, got = ref.metrics.as_dict(), ros_result.metrics.as_dict()
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == (pytest.approx(value, abs=1e-9) if isinstance(value, float)
                            else value), key


def test_a_sweep_runs_on_mujoco(tmp_path, capsys):
    from asrc_ros.cli import sweep
    out = tmp_path / 'sweep'
    assert sweep.main(['--params-file', str(CONFIG / 'pioneer3_mujoco.yaml'), '--params-file',
                       'asrc1', '--monte-carlo', '2', '--perturb',
                       'pioneer3_mujoco.floor_friction=0.5:1.5', '--duration', '2',
                       '--workers', '0', '--out', str(out), '--json']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['done'] == 2 and summary['failed'] == 0
    import pyarrow.parquet as pq
    rows = pq.read_table(out / 'runs.parquet').to_pylist()
    assert all(r['bounded'] and r['plant'] == 'pioneer3_mujoco' and 0 < r['rms_ep_m'] < 0.2
               for r in rows)
