"""The metrics, each on synthetic signals whose answer is worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asrc_ros.core.loop.experiment import metrics_of, settling_time
from asrc_ros.core.laws.asrc import AsrcLaw, AsrcParams
from asrc_ros.core.laws.base import Branch
from asrc_ros.core.plants.pioneer3 import PlantParams

R, B, D = 0.097, 0.381, 0.02
N = 101
T = 0.02


def straight(lag_rad: np.ndarray, tau_r=None, tau_l=None, norm_e_f=None,
             offset: float = 0.0) -> dict:
    """Both wheels of the desired robot turn 0.1 rad a sample from ``offset``.

    A straight line along x from the start pose; the robot's wheels lag by ``lag_rad``. Ground
    truth: the robot.
    """
    k = np.arange(N, dtype=float)
    qd = 0.1 * k + offset
    q = qd - lag_rad
    zeros = np.zeros(N)
    tau_r = zeros + 1.0 if tau_r is None else tau_r
    tau_l = zeros + 1.0 if tau_l is None else tau_l
    s = {'t': T * k, 'qd_r': qd, 'qd_l': qd, 'q_r': q, 'q_l': q,
         'tau_r': tau_r, 'tau_l': tau_l, 'norm_tau': np.hypot(tau_r, tau_l),
         'norm_e': np.sqrt(2.0) * lag_rad, 'norm_e_f': zeros if norm_e_f is None else norm_e_f,
         'x_truth': R * q + D, 'y_truth': zeros}
    return s


def test_e_p_is_the_rms_and_max_of_the_position_distance():
    lag = 0.01 * np.arange(N)                         # the wheels fall behind linearly
    m, _ = metrics_of(straight(lag), PlantParams())
    # on a straight line E_p_k = r * lag_k exactly: RMS = r c sqrt(mean k^2), max = r c (N-1)
    k = np.arange(N)
    assert m['rms_ep_m'] == pytest.approx(R * 0.01 * math.sqrt(np.mean(k ** 2.0)), rel=1e-12)
    assert m['max_ep_m'] == pytest.approx(R * 0.01 * (N - 1), rel=1e-12)
    assert m['rms_ep_truth_m'] == pytest.approx(m['rms_ep_m'], rel=1e-9)  # truth = the robot
    assert m['rms_e_rad'] == pytest.approx(math.sqrt(2) * 0.01 * math.sqrt(np.mean(k ** 2.0)))
    # the mean would be r c (N-1)/2: a different number, so a mean in place of the RMS fails
    assert m['rms_ep_m'] != pytest.approx(R * 0.01 * (N - 1) / 2, rel=1e-3)


def test_rms_tau_and_max_tau():
    tau_r = np.where(np.arange(N) % 2 == 0, 3.0, -3.0)
    tau_l = np.full(N, 4.0)
    m, _ = metrics_of(straight(np.zeros(N), tau_r, tau_l), PlantParams())
    assert m['rms_tau'] == 5.0 and m['max_tau'] == 5.0       # |(+-3, 4)| = 5


def test_chattering_counts_the_sign_changes_per_second_and_wheel():
    tau_r = np.where(np.arange(N) % 2 == 0, 3.0, -3.0)              # N - 1 = 100 changes
    tau_l = np.where(np.arange(N) < 50, 2.0, -2.0)                  # 1 change
    m, _ = metrics_of(straight(np.zeros(N), tau_r, tau_l), PlantParams())
    span = T * (N - 1)                                              # 2.0 s
    assert m['chatter_hz'] == pytest.approx((100 + 1) / 2 / span)
    # ripple: RMS of the sample-to-sample change over RMS |tau|
    dr, dl = np.diff(tau_r), np.diff(tau_l)
    ripple = math.sqrt(np.mean(dr ** 2) + np.mean(dl ** 2)) / math.sqrt(np.mean(9.0 + 4.0))
    assert m['tau_ripple'] == pytest.approx(ripple)


def test_settling_time_is_the_start_of_the_stay_inside_the_band():
    t = T * np.arange(N)
    e_f = np.ones(N)
    e_f[30:] = 0.2
    e_f[40] = 0.6                                                   # out again once
    assert settling_time(t, e_f, 0.5) == pytest.approx(t[41])
    assert settling_time(t, np.full(N, 0.2), 0.5) == 0.0          # always inside
    e_f[-1] = 0.7
    assert settling_time(t, e_f, 0.5) is None                       # ends outside
    assert settling_time(t, e_f, None) is None
    m, _ = metrics_of(straight(np.zeros(N), norm_e_f=np.where(np.arange(N) < 60, 1.0, 0.1)),
                      PlantParams(), band=0.5)
    assert m['settling_s'] == pytest.approx(60 * T)


def test_the_growth_condition_is_strict_at_e_dot_e_zero():
    # e^T e_dot = 0 exactly, ||e_f|| >= varpi, gains positive, gamma > beta: the 'otherwise'
    # branch of eqs. (gain 13) / (gain 223): the gains decay (> 0 would make them grow)
    law = AsrcLaw(AsrcParams())
    law.step([0.6, 0.0], [0.0, 0.5], T)                 # e_f = (0.6, 0.5), e . e_dot = 0
    assert law.state.e_dot_e == 0.0 and law.state.triggers == (False, False, False)
    assert law.state.branch is Branch.DECAY and law.state.gamma < 20.0
    law = AsrcLaw(AsrcParams())
    law.step([0.6, 0.0], [1e-9, 0.5], T)                # the least positive e . e_dot: grow
    assert law.state.branch is Branch.GROW and law.state.gamma > 20.0


def test_a_plant_without_a_base_has_the_joint_metrics_and_no_e_p():
    from asrc_ros.core.plants.arm2 import Arm2Params
    k = np.arange(N, dtype=float)
    norm_e = 0.01 * k                                   # 0 .. 1 rad
    tau = {f'tau_{j}': np.where(np.arange(N) % (i + 2) == 0, 1.0, -1.0)
           for i, j in enumerate(('1', '2', '3'))}
    s = {'t': T * k, 'norm_e': norm_e, 'norm_e_f': norm_e, **tau,
         'norm_tau': np.sqrt(3.0) * np.ones(N), 'gamma': np.linspace(5.0, 2.0, N)}
    m, derived = metrics_of(s, Arm2Params(), band=0.5, controller='asrc')
    assert m.base is None and derived == {} and 'rms_ep_m' not in m
    assert m.plant == 'arm2' and m.controller == 'asrc' and m.samples == N
    assert m.rms_e_rad == pytest.approx(0.01 * math.sqrt(np.mean(k ** 2)), rel=1e-12)
    assert m.max_e_rad == pytest.approx(1.0) and m.rms_tau == pytest.approx(math.sqrt(3.0))
    # sign changes: joint 1 every sample (100), joint 2 at each edge of its 1-in-3 pattern,
    # joint 3 of its 1-in-4: counted from the signals themselves, per joint and second
    changes = sum(int(np.count_nonzero(np.diff(np.sign(x)) != 0)) for x in tau.values())
    assert m.chatter_hz == pytest.approx(changes / 3 / (T * (N - 1)))
    assert m.final_gains == {'gamma': pytest.approx(2.0)}
    assert m['final_gamma'] == m.final_gains['gamma']
    assert m.settling_s is None                         # ends at 1.0 > 0.5: outside the band
    assert dict(m) == m.as_dict() and 'base' not in m and 'final_gains' not in m


def test_e_p_from_the_zero_pose_by_rates_and_over_the_last_half():
    # the desired wheels start at 0.5 rad: from the pose where the wheels read 0 the desired
    # robot starts r * 0.5 ahead; integrating the rates alone both start together
    lag = 0.01 * np.arange(N)
    m, derived = metrics_of(straight(lag, offset=0.5), PlantParams())
    k = np.arange(N)
    assert m['rms_ep_m'] == pytest.approx(R * 0.01 * math.sqrt(np.mean(k ** 2.0)), rel=1e-12)
    assert m['rms_ep_rates_m'] == pytest.approx(
        R * math.sqrt(np.mean((0.5 - 0.01 * k) ** 2)), rel=1e-9)
    np.testing.assert_allclose(derived['x_des'] - derived['x_enc'], R * lag, atol=1e-12)
    # the last half: samples from t_end / 2 on (k = 50 .. 100)
    assert m['rms_ep_last_half_m'] == pytest.approx(
        R * 0.01 * math.sqrt(np.mean(k[50:] ** 2.0)), rel=1e-12)


def test_rates_and_duration_on_a_short_run_that_starts_late():
    # 26 samples from t = 5 s: 0.5 s between the first and last sample, 0.52 s of run
    s = {key: v[:26] for key, v in straight(np.zeros(N)).items()}
    s['t'] = 5.0 + s['t']
    s['tau_r'] = np.where(np.arange(26) % 2 == 0, 1.0, -1.0)     # 25 sign changes
    m, _ = metrics_of(s, PlantParams())
    assert m['chatter_hz'] == pytest.approx((25 + 0) / 2 / 0.5)
    assert m['duration_s'] == pytest.approx(5.0 + 0.5 + T)      # the last stamp plus a period
    assert m['samples'] == 26


def test_two_samples_and_one():
    s = {key: v[:2] for key, v in straight(np.zeros(N)).items()}
    s['tau_r'] = np.array([1.0, 3.0])
    s['norm_tau'] = np.hypot(s['tau_r'], s['tau_l'])            # sqrt(2), sqrt(10)
    m, _ = metrics_of(s, PlantParams())
    # ripple: sqrt(mean(diff_r^2) + mean(diff_l^2)) / RMS ||tau|| = 2 / sqrt((2 + 10) / 2)
    assert m['tau_ripple'] == pytest.approx(2.0 / math.sqrt(6.0))
    assert m['duration_s'] == pytest.approx(2 * T)
    one = {key: v[:1] for key, v in straight(np.zeros(N)).items()}
    m, _ = metrics_of(one, PlantParams())
    assert m['tau_ripple'] == 0.0 and m['chatter_hz'] == 0.0 and m['duration_s'] == 0.0
