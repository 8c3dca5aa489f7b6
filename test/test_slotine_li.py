"""Slotine-Li: known answers, the arm's regressor identity, Lyapunov, errors, the registry."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from asrc_ros.core.plants.arm2 import Arm2, Arm2Params, inertia_parameters
from asrc_ros.core.config.files import load_params
from asrc_ros.core.params.errors import InputError, ParameterError
from asrc_ros.core.loop.experiment import run, run_many, settling_band
from asrc_ros.core.laws.slotine_li import SlotineLiLaw, SlotineLiParams
from asrc_ros.core.plants.arm2 import arm2_regressor
from asrc_ros.core.plants.base import regressors
from asrc_ros.core.laws.base import LAWS, final_gains, law_of_signals, make_law
from asrc_ros.core.config.schema import CONTROLLER, defaults
from asrc_ros.core.loop.session import ControllerConfig, ControlSession

CONFIG = Path(__file__).resolve().parents[1] / 'config'
KIND = SlotineLiLaw.kind
ROBOT = regressors()['robot']


def close(a, b, tol=1e-12):
    np.testing.assert_allclose(a, b, rtol=tol, atol=tol)


# ------------------------------------------------------------------------------ known answers

def test_one_robot_step_by_hand():
    law = SlotineLiLaw(regressor=ROBOT, params=SlotineLiParams(
        Lambda=2.0, K_D=[10.0, 20.0], Gamma=[1, 2, 3, 4, 5],
        theta_hat0=[10.0, 1.0, 12.0, 3.0, 20.0], coulomb_velocity=0.5))
    e, e_dot, dt = [0.1, -0.2], [0.3, 0.05], 0.02
    q, q_dot, qd_ddot = [1.0, 2.0], [0.5, -1.0], [0.4, -0.6]
    tau = law.step(e, e_dot, dt, q=q, q_dot=q_dot, qd_ddot=qd_ddot)
    s = [0.3 + 0.2, 0.05 - 0.4]                           # e_dot + Lambda e
    a = [0.4 - 0.6, -0.6 - 0.1]                           # qd_ddot - Lambda e_dot
    sg = [math.tanh(0.5 / 0.5), math.tanh(-1.0 / 0.5)]
    Y = [[a[0], a[1], 0.0, 0.5, sg[0]], [0.0, a[0], a[1], -1.0, sg[1]]]
    th = [10.0, 1.0, 12.0, 3.0, 20.0]
    ff = [sum(y * t for y, t in zip(row, th)) for row in Y]
    close(tau, [ff[0] - 10.0 * s[0], ff[1] - 20.0 * s[1]])
    close(law.e_f, s)
    gam = [1, 2, 3, 4, 5]
    close(law.state.theta_hat, [th[k] - dt * gam[k] * (Y[0][k] * s[0] + Y[1][k] * s[1])
                                for k in range(5)])
    names = law.signal_names()
    assert names == ('theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'theta_hat_3', 'theta_hat_4',
                     'norm_tau_ff', 'branch', 'clipped')
    sig = dict(zip(names, law.signals()))
    assert [sig[f'theta_hat_{k}'] for k in range(5)] == th          # the estimate used
    assert sig['norm_tau_ff'] == pytest.approx(math.hypot(*ff), rel=1e-12)
    assert sig['clipped'] == 0.0 and law.state.norm_e == pytest.approx(math.hypot(*e))


def test_the_projection_stops_the_estimate_on_its_box():
    law = SlotineLiLaw(regressor=ROBOT, params=SlotineLiParams(
        Gamma=1e5, theta_hat_min=[0, -1, 0, 0, 0], theta_hat_max=2.0, theta_hat0=1.0))
    for _ in range(3):
        law.step([1.0, 1.0], [5.0, -5.0], 0.02, q=[0, 0], q_dot=[3.0, -3.0],
                 qd_ddot=[50.0, -50.0])
    assert law.state.clipped
    assert all(lo <= t <= 2.0 for t, lo in zip(law.state.theta_hat, [0, -1, 0, 0, 0]))
    law.set_params(SlotineLiParams(Gamma=1e5, theta_hat_min=0.0, theta_hat_max=0.5,
                                   theta_hat0=0.5))
    assert max(law.state.theta_hat) <= 0.5 and min(law.state.theta_hat) >= 0.0


# ------------------------------------------------------------------------------ the arm

def _true_theta(p: Arm2Params, payload: bool = False) -> list[float]:
    th1, th2, th3, k1, k2 = inertia_parameters(p, payload)
    return [th1, th2, th3, k1, k2, *p.viscous_friction, *p.coulomb_friction]


def test_arm_regressor_times_the_true_parameters_is_the_arms_dynamics():
    arm = Arm2()
    p = arm.params
    theta = _true_theta(p)
    vc = 0.05
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, w, v, a = (rng.uniform(-3, 3, 2) for _ in range(4))
        Y = [[0.0] * 9, [0.0] * 9]
        arm2_regressor(q, w, v, a, vc, Y)
        M = np.array(arm.mass_matrix(q))
        C = np.array(arm.coriolis(q, w))
        g = np.array(arm.gravity(q))
        f = np.array(p.viscous_friction) * w + np.array(p.coulomb_friction) * np.tanh(w / vc)
        close(np.array(Y) @ theta, M @ a + C @ v + g + f, 1e-11)


def _rigid_arm(q, w, tau, th):
    """The exact arm's acceleration without friction or disturbance (floats, 2 x 2 solve)."""
    th1, th2, th3, k1, k2 = th
    c2, h = math.cos(q[1]), th2 * math.sin(q[1])
    m11, m12, m22 = th1 + 2.0 * th2 * c2, th3 + th2 * c2, th3
    s12 = math.sin(q[0] + q[1])
    r1 = tau[0] + h * w[1] * w[0] + h * (w[0] + w[1]) * w[1] - k1 * math.sin(q[0]) - k2 * s12
    r2 = tau[1] - h * w[0] * w[0] - k2 * s12
    det = m11 * m22 - m12 * m12
    return ((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)


def test_lyapunov_on_the_exact_arm_the_error_vanishes_and_the_estimate_stays_bounded():
    """V = s^T M s / 2 + theta_tilde^T Gamma^-1 theta_tilde / 2 never grows (to O(T))."""
    arm = Arm2(Arm2Params(viscous_friction=(0.0, 0.0), coulomb_friction=(0.0, 0.0)))
    theta = np.array(_true_theta(arm.params))
    th = tuple(theta[:5])
    gamma = np.array([5.0, 5.0, 5.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0])  # friction held at 0
    law = make_law(KIND, {'regressor': 'arm2', 'n_theta': 9, 'Lambda': 10.0,
                          'K_D': [50.0, 5.0], 'Gamma': gamma.tolist(), 'theta_hat0': 0.0},
                   regressor=regressors()['arm2'])
    T, h = 1e-3, 5e-4
    A, om = (0.6, 0.8), (2 * math.pi * 0.2, 2 * math.pi * 0.3)
    q, w = (0.0, 0.0), (0.0, 0.0)
    inv = np.divide(1.0, gamma, out=np.zeros_like(gamma), where=gamma > 0)
    V, norm_e = [], []
    for k in range(10000):
        t = k * T
        qd = [a * (1 - math.cos(o * t)) for a, o in zip(A, om)]
        qd_dot = [a * o * math.sin(o * t) for a, o in zip(A, om)]
        qd_ddot = [a * o * o * math.cos(o * t) for a, o in zip(A, om)]
        e = [q[i] - qd[i] for i in range(2)]
        e_dot = [w[i] - qd_dot[i] for i in range(2)]
        s = np.add(e_dot, np.multiply(10.0, e))
        tilde = np.array(law.state.theta_hat) - theta
        V.append(0.5 * s @ np.array(arm.mass_matrix(q)) @ s + 0.5 * tilde @ (inv * tilde))
        norm_e.append(math.hypot(*e))
        tau = law.step(e, e_dot, T, q=q, q_dot=w, qd_ddot=qd_ddot)
        for _ in range(2):                              # RK4 with the input held
            def f(x, v):
                return v, _rigid_arm(x, v, tau, th)
            k1 = f(q, w)
            k2 = f([q[i] + h / 2 * k1[0][i] for i in range(2)],
                   [w[i] + h / 2 * k1[1][i] for i in range(2)])
            k3 = f([q[i] + h / 2 * k2[0][i] for i in range(2)],
                   [w[i] + h / 2 * k2[1][i] for i in range(2)])
            k4 = f([q[i] + h * k3[0][i] for i in range(2)],
                   [w[i] + h * k3[1][i] for i in range(2)])
            q = [q[i] + h / 6 * (k1[0][i] + 2 * k2[0][i] + 2 * k3[0][i] + k4[0][i])
                 for i in range(2)]
            w = [w[i] + h / 6 * (k1[1][i] + 2 * k2[1][i] + 2 * k3[1][i] + k4[1][i])
                 for i in range(2)]
    V = np.array(V)
    assert np.max(np.diff(V)) <= 1e-5 * V[0]                # non-increasing, to the sampling
    assert V[-1] < 0.05 * V[0]                              # (here 0.03: s and theta_tilde)
    assert max(norm_e[-1000:]) < min(0.25 * max(norm_e), 4e-3)     # the error fades
    assert not law.state.clipped and np.all(np.abs(law.state.theta_hat) < 50.0)


# ------------------------------------------------------------------------------ errors

@pytest.mark.parametrize('kwargs, fragment', [
    ({'K_D': -1.0}, 'K_D = -1.0: must be positive definite'),
    ({'Lambda': [1.0, 2.0, 3.0]}, 'Lambda = [1.0, 2.0, 3.0]: must have 1 (scalar), 2'),
    ({'Gamma': -1.0}, 'Gamma = [-1.0, -1.0, -1.0, -1.0, -1.0]: every entry must be in [0,'),
    ({'Gamma': [1.0, 2.0]}, 'Gamma = [1.0, 2.0]: must have 1 or 5 entries, not 2'),
    ({'theta_hat0': 5.0, 'theta_hat_max': 1.0}, 'theta_hat0 = [5.0, 5.0, 5.0, 5.0, 5.0]: '
                                                'entry 0 must be in [theta_hat_min'),
    ({'coulomb_velocity': 0.0}, 'coulomb_velocity = 0.0: must be in [1e-05, 10]'),
])
def test_bad_parameters_name_value_and_constraint(kwargs, fragment):
    with pytest.raises(ParameterError) as info:
        SlotineLiParams(**kwargs)
    assert fragment in str(info.value) and '\n' not in str(info.value)


def test_a_node_parameter_error_names_the_group():
    values = {**defaults('asrc_controller'), 'controller': KIND, f'{KIND}.K_D': [0.0]}
    with pytest.raises(ParameterError, match=rf'^{KIND}\.K_D = \[0\.0\]: must be positive'):
        ControllerConfig.from_values(values)
    with pytest.raises(ParameterError, match='2-joint regressor of 5 parameters; the controller '
                                             'has 3'):
        SlotineLiLaw(regressor=ROBOT, params=SlotineLiParams(n=3))
    with pytest.raises(ParameterError, match=rf"^{KIND}\.regressor = 'wheelbarrow': must be one "
                                             rf"of {re.escape(str(sorted(regressors())))}"):
        ControllerConfig.from_values({**values, f'{KIND}.K_D': [1.0],
                                      f'{KIND}.regressor': 'wheelbarrow'})
    with pytest.raises(ParameterError, match="needs the plant's regressor"):
        SlotineLiLaw(SlotineLiParams())


def test_non_finite_or_missing_inputs_are_refused_and_the_state_kept():
    law = SlotineLiLaw(regressor=ROBOT, params=SlotineLiParams(theta_hat0=1.0))
    law.step([0.1, 0.1], [0.0, 0.0], 0.02, q=[0, 0], q_dot=[0, 0], qd_ddot=[0, 0])
    before = repr(law.state)
    ok = dict(q=[0.0, 0.0], q_dot=[0.0, 0.0], qd_ddot=[0.0, 0.0])
    bad = [(([math.nan, 0.0], [0.0, 0.0], 0.02), ok), (([0.0, 0.0], [0.0, 0.0], 0.0), ok),
           (([0.0, 0.0], [0.0, 0.0], 0.02), {**ok, 'q': [math.inf, 0.0]}),
           (([0.0, 0.0], [0.0, 0.0], 0.02), {**ok, 'qd_ddot': [0.0, math.nan]}),
           (([0.0, 0.0], [0.0, 0.0], 0.02), {**ok, 'q_dot': [0.0]}),
           (([0.0, 0.0], [0.0, 0.0], 0.02), {}),
           (([1e307, 0.0], [1e307, 0.0], 0.02), ok)]           # the input overflows
    for args, kw in bad:
        with pytest.raises(InputError):
            law.step(*args, **kw)
    assert repr(law.state) == before


# ------------------------------------------------------------------------------ the registry

def test_the_law_is_registered_and_described_by_its_class():
    assert LAWS[KIND] is SlotineLiLaw
    spec = next(s for s in CONTROLLER if s.name == 'controller')
    assert KIND in spec.choices and f'{KIND}.*' in spec.description
    names = {s.name for s in CONTROLLER}
    assert {f'{KIND}.Lambda', f'{KIND}.K_D', f'{KIND}.Gamma', f'{KIND}.regressor'} <= names
    assert {f'theta_hat_{i}' for i in range(9)} <= set(final_gains())
    assert law_of_signals(SlotineLiLaw(regressor=ROBOT).signal_names()) == KIND
    assert settling_band({'controller': KIND}) is None
    assert regressors()['robot'].names[0] == 'm11' and len(regressors()['arm2'].names) == 9
    spec = next(s for s in CONTROLLER if s.name == f'{KIND}.regressor')
    assert set(spec.choices) == set(regressors()) >= {'robot', 'arm2'}


@pytest.fixture(scope='module')
def robot_params():
    return load_params([CONFIG / 'slotine_li.yaml'])


def test_the_session_gives_the_law_the_joint_state(robot_params):
    session = ControlSession(robot_params['asrc_controller'])
    assert session.law.kind == KIND
    out = session.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    assert out.kind == 'command' and all(map(math.isfinite, out.tau))
    rec = dict(zip(session.signal_names, session.record()))
    assert rec['theta_hat_0'] == 0.0 and rec['norm_tau_ff'] == 0.0
    out = session.on_sample(20_000_000, (0.01, 0.02), (0.5, 0.4))
    assert session.law.state.theta_hat != [0.0] * 5             # it adapted


def test_headless_runs_take_the_python_loop_and_sweeps_agree(robot_params):
    c, s = robot_params['asrc_controller'], robot_params['asrc_simulator']
    ref = run(c, s, 1.0, compiled=False)
    fast = run(c, s, 1.0)                       # not compiled: the Python loop, the same
    many = run_many([(c, s), (c, s)], 1.0, metrics_only=True)
    assert ref.metrics.as_dict() == fast.metrics.as_dict() == many[0].metrics.as_dict()
    assert ref.metrics.controller == KIND and len(ref.t) == 50
    assert set(ref.metrics.final_gains) == {f'theta_hat_{i}' for i in range(5)}


def test_a_bag_of_a_run_names_its_law_from_the_parameters(robot_params, tmp_path):
    from asrc_ros.analysis.bag import read_run
    from asrc_ros.analysis.synth import write_run_bag
    result = run(robot_params['asrc_controller'], robot_params['asrc_simulator'], 1.0)
    got = read_run(write_run_bag(result, robot_params, tmp_path / 'bag'))
    assert got.params['asrc_controller']['controller'] == KIND == got.kind
    assert got.result.metrics.rms_e_rad == pytest.approx(result.metrics.rms_e_rad, rel=1e-12)


@pytest.mark.parametrize('name, bound', [('slotine_li', 0.06), ('arm2_slotine_li', 0.02)])
def test_the_shipped_configs_track_and_stay_bounded(name, bound):
    params = load_params([CONFIG / f'{name}.yaml'])
    r = run(params['asrc_controller'], params['asrc_simulator'], 4.0 if 'arm' in name else 20.0)
    assert r.metrics.controller == KIND
    assert r.metrics.rms_e_rad < bound * (4 if 'arm' not in name else 1)
    assert all(math.isfinite(v) for v in r.metrics.final_gains.values())
    assert np.all(np.isfinite(r.signals['norm_tau']))


def test_a_sweep_compares_it_with_the_paper_laws_and_each_row_is_asrc_run(capsys):
    import json

    from asrc_ros.cli import run as run_cli
    from asrc_ros.sweep.plan import SweepPlan
    from asrc_ros.sweep.runner import run_one
    plan = SweepPlan(params_files=('pioneer3',), compare=('asrc1', 'asmc', KIND), duration=1.0)
    rows = [run_one(plan, spec)[0] for spec in plan.runs()]
    assert [r['controller'] for r in rows] == ['asrc', 'asmc', KIND]
    assert all(r['error'] == '' and r['bounded'] for r in rows)
    assert run_cli.main(['--params-file', 'pioneer3', '--params-file', KIND, '--duration', '1',
                         '--json']) == 0
    ref = json.loads(capsys.readouterr().out)
    for key, value in ref.items():
        assert rows[2][key] == (pytest.approx(value, rel=1e-12, abs=1e-15)
                                if isinstance(value, float) else value), key


def test_whatif_with_the_recorded_gains_reproduces_the_recorded_torques(robot_params, tmp_path,
                                                                        capsys):
    import json

    from asrc_ros.analysis.synth import write_run_bag
    from asrc_ros.cli.whatif import main
    result = run(robot_params['asrc_controller'], robot_params['asrc_simulator'], 1.0)
    bag = write_run_bag(result, robot_params, tmp_path / 'bag')
    assert main([str(bag), '--out', str(tmp_path / 'whatif'), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['controller'] == KIND and out['matched'] == out['samples'] == 50
    assert out['max_tau_difference'] == 0.0
