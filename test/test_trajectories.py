"""Trajectories and odometry: derivatives, the lawn mower's turns, online vs vectorized poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asrc_ros.core.plants import odometry
from asrc_ros.core.params.errors import ParameterError
from asrc_ros.core.reference.trajectories import Circle, LawnMower, Straight, make_trajectory


def test_circle_is_the_papers():
    q, q_dot, q_ddot = Circle().sample(2.0)
    assert q == pytest.approx((8.0 + math.pi / 10, 6.0 + math.pi / 10))
    assert q_dot == (4.0, 3.0) and q_ddot == (0.0, 0.0)


def test_straight_has_equal_wheels():
    q, q_dot, _ = Straight(rate=2.5).sample(4.0)
    assert q[0] == q[1] and q_dot == (2.5, 2.5)


@pytest.mark.parametrize('traj', [Circle(), Straight(), LawnMower()])
def test_derivatives_match_finite_differences(traj):
    h = 1e-5
    for t in np.linspace(0.1, 35.0, 157):
        q_m, qd_m, _ = traj.sample(t - h)
        q_p, qd_p, _ = traj.sample(t + h)
        _, q_dot, q_ddot = traj.sample(t)
        np.testing.assert_allclose(q_dot, (np.subtract(q_p, q_m)) / (2 * h), atol=1e-5)
        np.testing.assert_allclose(q_ddot, (np.subtract(qd_p, qd_m)) / (2 * h), atol=1e-3)


def test_lawnmower_turns_by_180_degrees_alternately():
    lm = LawnMower(leg_time=6.0, turn_time=3.0, ramp_time=0.5)
    r, b = lm.wheel_radius, lm.track_width

    def heading(t):
        q, _, _ = lm.sample(t)
        q0, _, _ = lm.sample(0.0)
        return r * ((q[0] - q0[0]) - (q[1] - q0[1])) / b

    assert heading(6.0) == pytest.approx(0.0, abs=1e-12)
    assert heading(9.0) == pytest.approx(math.pi, rel=1e-12)          # left turn
    assert heading(15.0) == pytest.approx(math.pi, rel=1e-12)
    assert heading(18.0) == pytest.approx(0.0, abs=1e-12)             # right turn back
    assert heading(18.0 + 9.0) == pytest.approx(math.pi, rel=1e-12)   # periodic


def test_bad_trajectory_parameters():
    with pytest.raises(ParameterError, match=r"trajectory.kind = 'spiral': must be one of"):
        make_trajectory({'trajectory.kind': 'spiral'})
    with pytest.raises(ParameterError, match='trajectory.kind .* drives two wheels'):
        make_trajectory({'trajectory.kind': 'circle'}, n=3)
    with pytest.raises(ParameterError, match='trajectory.offset .* 1 or 3 entries'):
        make_trajectory({'trajectory.kind': 'sinusoid', 'trajectory.offset': [0.0, 1.0]}, n=3)
    with pytest.raises(ParameterError, match='lawnmower_ramp_time'):
        LawnMower(turn_time=1.0, ramp_time=0.8)
    with pytest.raises(ParameterError, match='circle_rates'):
        Circle(rates=(1.0, 2.0, 3.0))


def test_online_and_batch_odometry_are_one_update_compiled_or_not():
    """integrate() is Odometry.update sample after sample: equal to the bit, compiled or as
    Python, and row 0 takes the move from q_start when one is given."""
    rng = np.random.default_rng(1)
    q = np.cumsum(rng.normal(0.05, 0.02, size=(500, 2)), axis=0)
    poses = odometry.integrate(q[:, 0], q[:, 1], 0.097, 0.381, 0.02)
    odo = odometry.Odometry(0.097, 0.381, 0.02)
    online = [odo.pose]
    for k in range(1, len(q)):
        online.append(odo.update(q[k, 0] - q[k - 1, 0], q[k, 1] - q[k - 1, 1]))
    np.testing.assert_array_equal(poses, np.array(online))
    as_python = np.empty_like(poses)
    odometry.POSES.py(q[:, 0], q[:, 1], q[0, 0], q[0, 1], 0.097, 0.381, 0.02, 0.0, 0.0, 0.0,
                      as_python)
    np.testing.assert_array_equal(poses, as_python)
    moved = odometry.integrate(q[:, 0], q[:, 1], 0.097, 0.381, 0.02, q_start=(0.0, 0.0))
    first = odometry.Odometry(0.097, 0.381, 0.02).update(q[0, 0], q[0, 1])
    np.testing.assert_array_equal(moved[0], first)
    assert odometry.integrate([], [], 0.097, 0.381, 0.02).shape == (0, 3)
    with pytest.raises(ValueError, match='1-D of one length'):
        odometry.integrate(q[:, 0], q[:-1, 1], 0.097, 0.381, 0.02)


def test_the_carried_heading_stays_on_phi_and_the_arc_is_the_exact_one():
    """The odometry turns its heading's (cos, sin) by the half-turn instead of calling the C
    library each sample: after 200,000 steps (over an hour at 50 Hz), some sharper than the
    series' range, it still is (cos phi, sin phi) to 1e-12; one step is the exact arc."""
    rng = np.random.default_rng(2)
    r, b = 0.097, 0.381
    dq = rng.normal(0.03, 0.02, size=(200_000, 2))
    dq[::1000, 0] += 0.2                         # half-turns beyond the series' 0.02 rad
    odo = odometry.Odometry(r, b, 0.02)
    for dq_r, dq_l in dq.tolist():
        odo.update(dq_r, dq_l)
    assert abs(odo.c - math.cos(odo.phi)) < 1e-12 and abs(odo.s - math.sin(odo.phi)) < 1e-12
    for dq_r, dq_l in ((0.3, 0.1), (0.01, 0.012), (0.5, -0.5), (0.2, 0.2)):
        x, y, phi, c, s = odometry.arc_step(0.0, 0.0, 0.4, math.cos(0.4), math.sin(0.4), dq_r,
                                            dq_l, r, b)
        dphi = r * (dq_r - dq_l) / b
        ds = 0.5 * r * (dq_r + dq_l)
        radius_x = (math.sin(0.4 + dphi) - math.sin(0.4)) / dphi if dphi else math.cos(0.4)
        radius_y = (math.cos(0.4) - math.cos(0.4 + dphi)) / dphi if dphi else math.sin(0.4)
        assert x == pytest.approx(ds * radius_x, abs=1e-15)
        assert y == pytest.approx(ds * radius_y, abs=1e-15)
        assert (c, s) == pytest.approx((math.cos(phi), math.sin(phi)), abs=1e-15)


def test_odometry_follows_S_q_for_fine_steps():
    # Euler through eq. (S) with a tiny step converges to the exact-arc odometry.
    r, b, d = 0.097, 0.381, 0.02
    t = np.linspace(0.0, 3.0, 60001)
    wr, wl = 4.0 + np.sin(t), 3.0 - 0.5 * t
    dt = t[1] - t[0]
    qr = np.concatenate([[0.0], np.cumsum((wr[1:] + wr[:-1]) / 2 * dt)])
    ql = np.concatenate([[0.0], np.cumsum((wl[1:] + wl[:-1]) / 2 * dt)])
    exact = odometry.integrate(qr, ql, r, b, d)[-1]
    # reference: RK-free fine Euler on the 3 pose rates of S(q)
    x, y, phi = d, 0.0, 0.0
    for k in range(len(t) - 1):
        S = odometry.s_matrix(phi, r, b, d)
        wk = np.array([wr[k] + wr[k + 1], wl[k] + wl[k + 1]]) / 2
        rates = S[:3] @ wk
        x, y, phi = x + dt * rates[0], y + dt * rates[1], phi + dt * rates[2]
    np.testing.assert_allclose(exact, [x, y, phi], atol=2e-4)


def test_the_wheel_trajectories_normalize_and_name_what_they_refuse():
    c = Circle(rates=[4, 3], offset=0.5)
    assert c.rates == (4.0, 3.0) and c.offset == (0.5, 0.5)
    assert all(type(x) is float for x in (*c.rates, *c.offset))
    s = Straight(rate=2, offset=[0, 1])
    assert type(s.rate) is float and s.rate == 2.0 and s.offset == (0.0, 1.0)
    m = LawnMower(rate=3, leg_time=0, turn_time=3, ramp_time=1, offset=0)
    assert (m.rate, m.leg_time, m.turn_time, m.ramp_time, m.offset) == (3.0, 0.0, 3.0, 1.0,
                                                                        (0.0, 0.0))
    assert all(type(x) is float for x in (m.rate, m.leg_time, m.turn_time, m.ramp_time))
    cases = [(Circle, {'rates': [math.nan, 3.0]}, 'trajectory.circle_rates'),
             (Circle, {'offset': [0.0, math.inf]}, 'trajectory.offset'),
             (Straight, {'rate': math.nan}, 'trajectory.straight_rate'),
             (Straight, {'offset': 'x'}, 'trajectory.offset'),
             (LawnMower, {'rate': math.inf}, 'trajectory.lawnmower_rate'),
             (LawnMower, {'leg_time': -1.0}, 'trajectory.lawnmower_leg_time'),
             (LawnMower, {'turn_time': 0.0}, 'trajectory.lawnmower_turn_time'),
             (LawnMower, {'ramp_time': 0.0}, 'trajectory.lawnmower_ramp_time'),
             (LawnMower, {'ramp_time': 1.6}, 'trajectory.lawnmower_ramp_time'),
             (LawnMower, {'wheel_radius': 0.0}, 'wheel_radius'),
             (LawnMower, {'track_width': -0.1}, 'track_width'),
             (LawnMower, {'offset': [0.0, math.nan]}, 'trajectory.offset')]
    for cls, kwargs, name in cases:
        with pytest.raises(ParameterError) as info:
            cls(**kwargs)
        assert info.value.name == name, (cls.__name__, kwargs, str(info.value))
