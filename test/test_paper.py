"""
The paper's claims on the default plant profile, 60 s circle (Section III-B, Table 3).

Each claim is checked on the runs the paper made, with the paper's gains. What does *not*
reproduce is stated in the README and checked here in its reproduced, weaker form.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asrc_ros.core.config.files import apply_override, load_params
from asrc_ros.core.loop.experiment import run

CONFIG = Path(__file__).resolve().parents[1] / 'config'
RUNS = {
    'asrc_0.5': ('asrc1.yaml', ()),
    'asrc_0.3': ('asrc1.yaml', ('asrc.varpi=0.3',)),
    'asrc_0.1': ('asrc1.yaml', ('asrc.varpi=0.1',)),
    'asrc2': ('asrc2.yaml', ()),
    'asmc': ('asmc.yaml', ()),
}


def experiment(name, *extra):
    file, sets = RUNS[name]
    params = load_params([CONFIG / 'pioneer3.yaml', CONFIG / file])
    for text in (*sets, *extra):
        apply_override(params, text)
    return run(params['asrc_controller'], params['asrc_simulator'], 60.0)


@pytest.fixture(scope='module')
def runs():
    return {name: experiment(name) for name in RUNS}


def test_a_asrc_beats_asmc_and_table3_order(runs):
    ep = {k: r.metrics['rms_ep_m'] for k, r in runs.items()}
    assert ep['asrc_0.5'] < ep['asmc']
    assert ep['asrc_0.1'] <= ep['asrc_0.3'] <= ep['asrc_0.5']


@pytest.mark.parametrize('variant', ['pioneer3.disturbance_frequency=[0.4, 0.7]',
                                     'pioneer3.payload_positions=[-0.1, 0.12, 0.05]',
                                     'pioneer3.payload_first_on=2.0'])
def test_a_table3_order_survives_a_changed_profile(variant):
    ep = {k: experiment(k, variant).metrics['rms_ep_m']
          for k in ('asrc_0.1', 'asrc_0.3', 'asrc_0.5', 'asmc')}
    assert ep['asrc_0.1'] <= ep['asrc_0.3'] <= ep['asrc_0.5'] < ep['asmc']


def test_b_asmc_overestimation_then_underestimation(runs):
    s = runs['asmc'].signals
    t, K, ns = s['t'], s['K'], s['norm_e_f']
    eps = 0.5
    # overestimation: from the peak of ||s|| until ||s|| < epsilon, ||s|| falls towards 0 and
    # K still rises at every sample (paper: t = 0 - 1.2 s; here the robot is slower to start)
    k_in = int(np.argmax(ns < eps))
    k_peak = int(np.argmax(ns[:k_in]))
    assert t[k_in] - t[k_peak] >= 0.5
    assert np.all(np.diff(ns[k_peak:k_in]) < 0.0)
    assert np.all(np.diff(K[k_peak:k_in + 1]) > 0.0)
    # underestimation: once ||s|| < epsilon, K falls at every sample until ||s|| > epsilon
    k_out = k_in + int(np.argmax(ns[k_in:] >= eps))
    assert 30.0 < t[k_out] < 50.0                     # a long, monotone fall (paper: to 38.5 s)
    assert np.all(np.diff(K[k_in:k_out + 1]) < 0.0)
    assert K[k_out + 1] >= K[k_out]                   # and it grows again only then


def test_c_asrc_gains_fall_while_error_falls_and_hold_inside_varpi(runs):
    for name in ('asrc_0.5', 'asrc_0.3', 'asrc_0.1', 'asrc2'):
        s = runs[name].signals
        varpi = float(name.split('_')[1]) if '_' in name else 0.5
        gains = np.column_stack([s['theta_hat_0'], s['theta_hat_1'], s['gamma']])
        step = np.diff(gains, axis=0)                 # row k: change made by sample k
        e_dot_e = (s['e_r'] * s['e_dot_r'] + s['e_l'] * s['e_dot_l'])[:-1]
        outside = s['norm_e_f'][:-1] >= varpi
        above = (gains[:-1, 0] > 0) & (gains[:-1, 1] > 0) & (gains[:-1, 2] > 0.1)
        falling = outside & (e_dot_e <= 0.0) & above
        assert falling.sum() >= 3, name
        assert np.all(step[falling] <= 0.0) and np.all(step[falling][:, :2] < 0.0), name
        inside = ~outside
        assert inside.sum() > 1000, name
        assert np.all(step[inside] == 0.0), name


def test_d_asrc2_reaches_asrc1_accuracy(runs):
    def last30(r):
        s = r.columns()
        return np.sqrt(np.mean(s['E_p'][s['t'] >= 30.0] ** 2))
    a1, a2 = last30(runs['asrc_0.5']), last30(runs['asrc2'])
    assert abs(a2 - a1) <= 0.2 * a1
    # and starts worse: the low initial gains let the error grow first (Fig. 7)
    early = lambda r: r.derived['E_p'][r.t <= 2.0].max()   # noqa: E731
    assert early(runs['asrc2']) > early(runs['asrc_0.5'])


def test_stable_torque_of_the_papers_order_and_no_chattering_after_start(runs):
    for name, r in runs.items():
        s = r.signals
        assert np.all(np.isfinite(s['tau_r'])) and np.all(np.isfinite(s['tau_l']))
        # the paper's 67 - 90 Nm; here the friction of the circle sets it, ~72 units steady
        assert 75.0 < r.metrics['rms_tau'] < 95.0, name
        late = s['t'] >= 3.0
        for wheel in ('tau_r', 'tau_l'):
            tau = s[wheel][late]
            assert np.all(tau > 0.0), name                   # no zero crossing: no chattering
            ripple = np.sqrt(np.mean(np.diff(tau) ** 2)) / np.sqrt(np.mean(tau ** 2))
            assert ripple < 0.1, (name, ripple)


def test_varpi_01_chatters_during_start_up(runs):
    # Not reproduced: with varpi = 0.1 the 20 ms loop oscillates for about a second while
    # ||xi|| (hence rho_hat) is still large (README, 'What reproduces').
    for name in ('asrc_0.5', 'asrc_0.3'):
        assert runs[name].metrics['chatter_hz'] == 0.0
    assert runs['asrc_0.1'].metrics['chatter_hz'] > 0.0


@pytest.mark.parametrize('trajectory', ['circle', 'straight', 'lawnmower'])
@pytest.mark.parametrize('law', ['asrc1.yaml', 'asmc.yaml', 'pid.yaml'])
def test_every_law_tracks_every_trajectory(law, trajectory):
    params = load_params([CONFIG / 'pioneer3.yaml', CONFIG / law])
    apply_override(params, f'trajectory.kind={trajectory}')
    r = run(params['asrc_controller'], params['asrc_simulator'], 20.0)
    s = r.signals
    assert np.all(np.isfinite(s['tau_r'])) and np.all(np.isfinite(s['tau_l']))
    late = s['t'] >= 10.0
    # inside the boundary (varpi, epsilon = 0.5) e_f = e_dot + e keeps e within about the
    # boundary: 1.3 times it, after the start
    assert s['norm_e'][late].max() < 0.65
    assert r.metrics['max_ep_m'] < 0.45


# ------------------------------------------------------------------ the theory on the arm

def arm(file='arm2.yaml', *sets, duration=20.0):
    params = load_params([CONFIG / file])
    for text in sets:
        apply_override(params, text)
    return run(params['asrc_controller'], params['asrc_simulator'], duration)


@pytest.fixture(scope='module')
def arm_runs():
    out = {f'asrc_{v}': arm('arm2.yaml', f'asrc.varpi={v}') for v in (0.1, 0.3, 0.5, 1.0)}
    out['asmc'] = arm('arm2_asmc.yaml')
    return out


def test_arm_general_asrc_beats_asmc_and_the_error_shrinks_with_varpi(arm_runs):
    e = {k: r.metrics.rms_e_rad for k, r in arm_runs.items()}
    assert e['asrc_0.1'] <= e['asrc_0.3'] <= e['asrc_0.5'] <= e['asrc_1.0']
    assert e['asrc_0.3'] < 0.5 * e['asmc']                     # measured: 0.019 vs 0.084
    # with no more torque to do it (within 10 %)
    assert arm_runs['asrc_0.3'].metrics.rms_tau < 1.1 * arm_runs['asmc'].metrics.rms_tau
    assert e['asrc_0.3'] < 0.03 and arm_runs['asrc_0.3'].metrics.max_e_rad < 0.05


def test_arm_runs_the_general_law_within_its_bounds(arm_runs):
    for name, r in arm_runs.items():
        s = r.signals
        assert r.metrics.plant == 'arm2' and r.metrics.base is None
        assert np.all(np.abs(s['tau_1']) <= 150.0) and np.all(np.abs(s['tau_2']) <= 15.0)
        if name.startswith('asrc'):
            assert 'theta_hat_2' in s                           # Y = [1, |xi|, |xi|^2]
            gains = np.column_stack([s['theta_hat_0'], s['theta_hat_1'], s['theta_hat_2']])
            assert gains.max() <= 2.0 and gains.min() >= 0.0 and s['gamma'].min() >= 0.1
            assert s['saturated'].sum() == 0, name               # the sampled loop holds
    # the smaller varpi, the more the input switches (the price of the tighter band)
    chatter = [arm_runs[f'asrc_{v}'].metrics.chatter_hz for v in (0.1, 0.3, 0.5)]
    assert chatter[0] > chatter[1] > chatter[2]
