"""The simulated Pioneer 3: mass matrix, kinematics, friction, payload, encoders, integrator."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asrc_ros.core.plants import odometry
from asrc_ros.core.params.errors import InputError, ParameterError
from asrc_ros.core.plants.pioneer3_model import DECK_HALF_LENGTH, mass_matrix, mass_properties
from asrc_ros.core.plants.pioneer3 import Pioneer3, PlantParams

#: the plant takes N m; these tests' torques were written in the paper's command units
K = 300.0

QUIET = dict(disturbance_amplitude=(0.0, 0.0), slip_ratio=0.0, slip_per_nm=0.0,
             payload_mass=0.0)


def paper_M(m, I_bar, I_w, d, phi):
    """The 5 x 5 inertia matrix M(q) of eq. (sys w1)."""
    s, c = math.sin(phi), math.cos(phi)
    return np.array([[m, 0, m * d * s, 0, 0], [0, m, -m * d * c, 0, 0],
                     [m * d * s, -m * d * c, I_bar, 0, 0], [0, 0, 0, I_w, 0],
                     [0, 0, 0, 0, I_w]])


@settings(max_examples=100, deadline=None)
@given(st.floats(-DECK_HALF_LENGTH, DECK_HALF_LENGTH), st.floats(0.0, 20.0),
       st.floats(-math.pi, math.pi))
def test_mass_matrix_is_S_T_M_S_and_positive_definite(x, payload, phi):
    p = PlantParams(payload_mass=payload)
    mp = mass_properties(p, x)
    k1, k2 = mass_matrix(mp.m, mp.I_bar, p.wheel_inertia, p.wheel_radius, p.track_width, mp.d)
    S = odometry.s_matrix(phi, p.wheel_radius, p.track_width, mp.d)
    M_R = S.T @ paper_M(mp.m, mp.I_bar, p.wheel_inertia, mp.d, phi) @ S     # eq. (new m)
    np.testing.assert_allclose(M_R, [[k1, k2], [k2, k1]], rtol=1e-12, atol=1e-14)
    assert np.linalg.eigvalsh(M_R).min() > 0.0


@settings(max_examples=50, deadline=None)
@given(st.floats(-DECK_HALF_LENGTH, DECK_HALF_LENGTH), st.floats(-5, 5), st.floats(-5, 5))
def test_mass_matrix_is_the_rigid_bodys_kinetic_energy(x, wr, wl):
    # Robot and payload as two rigid bodies on the centre line; T = sum 1/2 m v^2 + 1/2 I w^2.
    p = PlantParams()
    r, b = p.wheel_radius, p.track_width
    v, w = r * (wr + wl) / 2, r * (wr - wl) / b          # axle-midpoint speed, yaw rate
    T = p.wheel_inertia * (wr ** 2 + wl ** 2) / 2
    for m, xc, inertia in ((p.base_mass, p.cm_offset, p.base_inertia),
                           (p.payload_mass, x, p.payload_inertia)):
        T += m * (v ** 2 + (w * xc) ** 2) / 2 + inertia * w ** 2 / 2
    mp = mass_properties(p, x)
    k1, k2 = mass_matrix(mp.m, mp.I_bar, p.wheel_inertia, r, b, mp.d)
    q_dot = np.array([wr, wl])
    assert 0.5 * q_dot @ np.array([[k1, k2], [k2, k1]]) @ q_dot == pytest.approx(T, rel=1e-12,
                                                                                 abs=1e-15)


def test_equal_wheel_speeds_drive_a_straight_line():
    plant = Pioneer3(PlantParams(**QUIET))
    for _ in range(100):
        plant.step([80.0 / K, 80.0 / K], 0.02)
    pose = plant.pose
    assert pose.x > 0.3
    assert abs(pose.y) < 1e-12 and abs(pose.phi) < 1e-12


def test_wheel_speeds_4_3_drive_the_papers_circle():
    p = PlantParams(**QUIET, viscous_friction=0.0, coulomb_friction=0.0, stribeck_friction=0.0)
    plant = Pioneer3(p)
    plant.w = [4.0, 3.0]
    xs, ys = [], []
    for _ in range(400):                                      # 8 s, more than a lap
        plant.step([0.0, 0.0], 0.02)
        xs.append(plant.x)
        ys.append(plant.y)
    radius = p.track_width / 2 * (4.0 + 3.0) / (4.0 - 3.0)  # (b/2)(w_r + w_l)/(w_r - w_l)
    assert radius == pytest.approx(1.3335)
    center = np.array([0.0, radius])                          # starts at 0 heading +x, turns left
    dist = np.hypot(np.array(xs) - center[0], np.array(ys) - center[1])
    np.testing.assert_allclose(dist, radius, rtol=1e-10)
    assert plant.w == [4.0, 3.0]


def test_payload_schedule_and_positions():
    p = PlantParams(payload_first_on=5.0, payload_on_time=5.0, payload_off_time=5.0,
                    payload_positions=(0.1, -0.12, 0.0))
    plant = Pioneer3(p)
    seen = []
    for k in range(2000):                                     # 40 s
        seen.append((round(plant.t, 6), plant.payload_on, plant.payload_x, plant.mass.m))
        plant.step([0.0, 0.0], 0.02)
    on = {t for t, is_on, _, _ in seen if is_on}
    # on during [5, 10), [15, 20), ...: 250 samples of 20 ms in each of the four windows
    assert min(on) == 5.0 and 9.98 in on and 10.0 not in on and 15.0 in on
    assert all(any(a <= t < a + 5.0 for a in (5.0, 15.0, 25.0, 35.0)) for t in on)
    assert len(on) == 4 * 250
    xs = [x for _, is_on, x, _ in seen if is_on]
    assert xs[0] == 0.1 and -0.12 in xs and 0.0 in xs
    masses = {m for *_, m in seen}
    assert masses == {9.0, 12.5}
    d_on = mass_properties(p, 0.1).d
    assert d_on == pytest.approx((9.0 * 0.02 + 3.5 * 0.1) / 12.5)


def test_encoder_quantization_and_velocity():
    p = PlantParams()
    plant = Pioneer3(p)
    for _ in range(50):
        plant.step([60.0 / K, 40.0 / K], 0.02)
    (qr, ql), (wr, wl) = plant.measure()
    res = 2 * math.pi / p.counts_per_rev
    assert p.counts_per_rev == 500 * 4 * 38.3
    for q_meas, q_true in ((qr, plant.q[0]), (ql, plant.q[1])):
        assert 0.0 <= q_true - q_meas < res
        assert (q_meas / res) == pytest.approx(round(q_meas / res), abs=1e-6)
    counts0 = plant.counts
    plant.step([60.0 / K, 40.0 / K], 0.02)
    (_, _), (wr, wl) = plant.measure()
    counts1 = plant.counts
    assert wr == pytest.approx((counts1[0] - counts0[0]) * res / 0.02, rel=1e-12)
    assert abs(wr - plant.w[0]) < 0.1


def test_energy_decays_with_zero_torque():
    plant = Pioneer3(PlantParams(**QUIET))
    plant.w = [4.0, -2.0]
    energy = []
    for _ in range(500):
        w = np.array(plant.w)
        energy.append(0.5 * w @ np.array([[plant.k1, plant.k2], [plant.k2, plant.k1]]) @ w)
        plant.step([0.0, 0.0], 0.02)
    assert np.all(np.diff(energy) <= 0.0)
    assert energy[-1] < 1e-6 * energy[0]


def test_the_accelerations_use_the_friction_bit_for_bit():
    """The step's accelerations take f(w) by a fast path: equal to friction() bit for bit."""
    plant = Pioneer3()
    for payload_on in (False, True):
        assert plant._w_sat < 1.0
        m11, m12 = plant._minv
        for w in np.linspace(-10.0, 10.0, 20001):
            w = float(w)
            dr, dl = 0.5 - plant.friction(w), -0.25 - plant.friction(-0.5 * w)
            expected = (m11 * dr + m12 * dl, m12 * dr + m11 * dl)
            assert plant.accel(w, -0.5 * w, 0.5, -0.25) == expected
        plant._switch_payload()


def test_rk4_converges_at_fourth_order():
    p = PlantParams(**QUIET)

    def final(rate):
        plant = Pioneer3(replace(p, integration_rate_hz=rate))
        plant.w = [0.05, -0.03]
        for k in range(25):
            plant.step([30.0 / K * math.sin(k / 3.0), 20.0 / K], 0.02)
        return np.array(plant.q + plant.w)

    ref = final(64000.0)
    e1, e2 = np.abs(final(1000.0) - ref).max(), np.abs(final(2000.0) - ref).max()
    assert e1 < 1e-7
    assert 8.0 < e1 / e2 < 24.0                                  # 2^4 = 16


def test_bad_plant_input_and_parameters():
    plant = Pioneer3()
    with pytest.raises(InputError, match='finite'):
        plant.step([math.nan, 0.0], 0.02)
    with pytest.raises(InputError, match='dt'):
        plant.step([0.0, 0.0], -0.02)
    with pytest.raises(ParameterError, match='integration_rate_hz'):
        PlantParams(integration_rate_hz=500.0)
    with pytest.raises(ParameterError, match='payload_positions'):
        PlantParams(payload_positions=(0.1, 2.0))
    with pytest.raises(ParameterError, match='wheel_radius'):
        PlantParams(wheel_radius=0.0)
    with pytest.raises(ParameterError, match='encoder_ppr'):
        PlantParams(encoder_ppr=500.5)


def test_slip_makes_ground_truth_lag_the_encoders():
    plant = Pioneer3(PlantParams(disturbance_amplitude=(0.0, 0.0), payload_mass=0.0))
    for _ in range(250):
        plant.step([70.0 / K, 70.0 / K], 0.02)
    odo = odometry.integrate(np.array([0.0, plant.q[0]]), np.array([0.0, plant.q[1]]),
                             0.097, 0.381, 0.02)
    truth = plant.pose
    assert 0.0 < odo[-1, 0] - truth.x < 0.05 * odo[-1, 0]
    assert all(0.005 <= s <= 0.2 for s in plant.slip)


def test_the_motors_saturate_at_their_torque_limit():
    p = PlantParams()
    limit = p.torque_limit_nm                                         # 3.0 N m
    over, at = Pioneer3(p), Pioneer3(p)
    for _ in range(10):
        over.step([7.0, -0.2], 0.02)
        at.step([limit, -0.2], 0.02)
    assert over.saturated and over.saturated_steps == 10 and not at.saturated
    assert over.tau_applied == [limit, -0.2]
    assert over.q == at.q and over.w == at.w                          # bit for bit
    over.step([0.0, 0.0], 0.02)
    assert not over.saturated and over.saturated_steps == 10


def test_a_step_that_would_leave_a_non_finite_state_is_undone():
    from asrc_ros.core.plants.base import PlantFault
    plant = Pioneer3()
    for _ in range(20):
        plant.step([80.0 / K, 60.0 / K], 0.02)
    q, t = list(plant.q), plant.t
    plant._minv = (math.inf, 0.0)              # a broken model (every input is validated)
    with pytest.raises(PlantFault, match='not finite'):
        plant.step([80.0 / K, 60.0 / K], 0.02)
    assert plant.q == q and plant.w == [0.0, 0.0] and plant.faults == 1
    assert plant.t == pytest.approx(t + 0.02)
    assert all(map(math.isfinite, plant.measure()[0] + plant.measure()[1]))
    plant._set_mass(plant.payload_x)           # the model mended: stepping carries on
    plant.step([80.0 / K, 60.0 / K], 0.02)
    assert all(map(math.isfinite, plant.q + plant.w)) and plant.faults == 1


def test_encoder_rates_are_over_the_velocity_window_however_often_read():
    p = PlantParams(**QUIET)
    plant = Pioneer3(p)
    for _ in range(50):
        plant.step([60.0 / K, 40.0 / K], 0.02)                     # up to speed
    res = 2 * math.pi / p.counts_per_rev
    readings = []
    for _ in range(40):                                    # read at 1 kHz
        plant.step([60.0 / K, 40.0 / K], 0.001)
        readings.append((plant.t, plant.counts, plant.measure()[1]))
    t, counts, (wr, wl) = readings[-1]
    t0, c0, _ = next(r for r in reversed(readings) if t - r[0] >= 0.02 - 1e-9)
    assert t - t0 == pytest.approx(0.02)
    assert wr == pytest.approx((counts[0] - c0[0]) * res / (t - t0), rel=1e-12)
    # close to the true rate (the window's lag under acceleration): a 1 ms count difference
    # could be off by a whole count, 0.082 rad/s
    assert abs(wr - plant.w[0]) < 0.03 < res / 0.001


def test_the_disturbance_drives_the_wheels_as_its_integral():
    """Friction, slip and payload off, zero torque from rest: M_R w_dot = -d_s(t), so
    w(T) = -M_R^-1 [a_r (1 - cos w_r T) / w_r, a_l sin(w_l T) / w_l]."""
    p = PlantParams(**QUIET, viscous_friction=0.0, coulomb_friction=0.0, stribeck_friction=0.0)
    p = replace(p, disturbance_amplitude=(0.2, 0.1), disturbance_frequency=(3.0, 5.0))
    plant = Pioneer3(p)
    for _ in range(10):
        plant.step([0.0, 0.0], 0.02)
    mass = mass_properties(p, None)
    k1, k2 = mass_matrix(mass.m, mass.I_bar, p.wheel_inertia, p.wheel_radius, p.track_width,
                         mass.d)
    om_r, om_l, t_end = 2 * math.pi * 3.0, 2 * math.pi * 5.0, 0.2
    impulse = [0.2 * (1.0 - math.cos(om_r * t_end)) / om_r, 0.1 * math.sin(om_l * t_end) / om_l]
    np.testing.assert_allclose(plant.w, -np.linalg.solve([[k1, k2], [k2, k1]], impulse),
                               rtol=1e-9)


@pytest.mark.parametrize('w', [(4.0, 3.0), (150.0, -50.0)])
def test_ground_truth_with_slip_is_the_circle_of_the_slipping_wheels(w):
    """Constant wheel rates with a constant slip: the axle turns at r (1 - s)(w_r - w_l) / b
    on the circle of radius (b/2)(w_r + w_l)/(w_r - w_l) (the fast case turns 2.9 degrees per
    integration step, past the series branch of the exact arc)."""
    p = PlantParams(**{**QUIET, 'slip_ratio': 0.1}, viscous_friction=0.0,
                    coulomb_friction=0.0, stribeck_friction=0.0)
    plant = Pioneer3(p)
    plant.w = list(w)
    for _ in range(10):
        plant.step([0.0, 0.0], 0.02)
    r, b = p.wheel_radius, p.track_width
    assert plant.slip == [0.1, 0.1]
    assert plant.phi == pytest.approx(r * 0.9 * (w[0] - w[1]) / b * 0.2, rel=1e-12)
    radius = b / 2 * (w[0] + w[1]) / (w[0] - w[1])
    assert math.hypot(plant.x, plant.y - radius) == pytest.approx(radius, rel=1e-12)


def test_the_substeps_recurrences_equal_sin_and_cos_at_every_stage_time():
    """_integrate's turned (sin, cos) of d_s and of the heading against math's, per substep.

    The reference is the direct form: d_s = a sin(om t) and a cos(om t) at each substep's
    midpoint and end, the arc's chord along cos/sin(phi + dphi / 2); over 2 s of 1 kHz
    substeps with a turning robot both agree to 1e-12.
    """
    from asrc_ros.core.plants.pioneer3_model import (accel as _accel, integrate as _integrate,
                                                     wheel_friction as _wheel_friction)
    rng = np.random.default_rng(3)
    args = dict(m11=4.0, m12=0.5, cv=0.06, fc=0.05, fs=0.02, inv_vs=10.0, inv_ve=100.0,
                sat=0.6, gr=0.97, gl=0.99, r=0.0975, b=0.33)
    om_r, om_l, a_r, a_l, h = 2 * math.pi * 0.5, 2 * math.pi * 0.3, 0.4, 0.3, 1e-3
    state = [0.0] * 7                                   # wr, wl, qr, ql, x, y, phi
    ref = [0.0] * 7
    for k in range(100):                                # 100 periods of 20 substeps
        t0, u_r, u_l = 0.02 * k, *(np.array([1.0, 0.1]) + rng.uniform(-0.3, 0.3, 2))
        pr1, pl1 = u_r - a_r * math.sin(om_r * t0), u_l - a_l * math.cos(om_l * t0)
        state = list(_integrate(0, 20, t0, h, *state, pr1, pl1, u_r, u_l, a_r, a_l, om_r,
                                om_l, *args.values()))[:7]
        wr, wl, qr, ql, x, y, phi = ref
        acc = [args[n] for n in ('m11', 'm12', 'cv', 'fc', 'fs', 'inv_vs', 'inv_ve', 'sat')]
        acc.append(_wheel_friction)
        for i in range(20):
            t_mid, t_end = t0 + (i + 0.5) * h, t0 + (i + 1) * h
            t_start = t0 + i * h
            p1 = (u_r - a_r * math.sin(om_r * t_start), u_l - a_l * math.cos(om_l * t_start))
            p2 = (u_r - a_r * math.sin(om_r * t_mid), u_l - a_l * math.cos(om_l * t_mid))
            p4 = (u_r - a_r * math.sin(om_r * t_end), u_l - a_l * math.cos(om_l * t_end))
            k1 = _accel(wr, wl, *p1, *acc)
            w2 = (wr + h / 2 * k1[0], wl + h / 2 * k1[1])
            k2 = _accel(*w2, *p2, *acc)
            w3 = (wr + h / 2 * k2[0], wl + h / 2 * k2[1])
            k3 = _accel(*w3, *p2, *acc)
            w4 = (wr + h * k3[0], wl + h * k3[1])
            k4 = _accel(*w4, *p4, *acc)
            dqr = h / 6 * (wr + 2 * (w2[0] + w3[0]) + w4[0])
            dql = h / 6 * (wl + 2 * (w2[1] + w3[1]) + w4[1])
            wr += h / 6 * (k1[0] + 2 * (k2[0] + k3[0]) + k4[0])
            wl += h / 6 * (k1[1] + 2 * (k2[1] + k3[1]) + k4[1])
            qr, ql = qr + dqr, ql + dql
            gqr, gql = args['gr'] * dqr, args['gl'] * dql
            dphi = args['r'] * (gqr - gql) / args['b']
            chord = 0.5 * args['r'] * (gqr + gql) * (math.sin(dphi / 2) / (dphi / 2)
                                                     if dphi else 1.0)
            x += chord * math.cos(phi + dphi / 2)
            y += chord * math.sin(phi + dphi / 2)
            phi += dphi
        ref = [wr, wl, qr, ql, x, y, phi]
        assert state == pytest.approx(ref, rel=1e-12, abs=1e-12), k
    assert abs(state[6]) > 1.0 and abs(state[0] - state[1]) > 0.5   # it turned, unevenly


def test_the_substeps_fast_forms_give_the_same_floats_where_they_hold():
    """_saturated_friction beyond +-sat and half_turn_series within 0.02, bit for bit."""
    from asrc_ros.core.plants.odometry import SERIES_HALF, half_turn, half_turn_series
    from asrc_ros.core.plants.pioneer3_model import (saturated_friction as _saturated_friction,
                                                     wheel_friction as _wheel_friction)
    robot = Pioneer3()
    c = (robot._cv, robot._coulomb, robot._fs, robot._inv_vs, robot._inv_ve, robot._w_sat)
    sat = robot._w_sat
    rng = np.random.default_rng(5)
    for w in np.append(sat + rng.exponential(2.0, 500), np.nextafter(sat, np.inf)):
        for v in (float(w), -float(w)):
            assert _saturated_friction(v, *c) == _wheel_friction(v, *c), v
    for half in np.concatenate([rng.uniform(-SERIES_HALF, SERIES_HALF, 500), [0.0]]):
        assert half_turn_series(float(half)) == half_turn(float(half)), half
