"""The control laws: known answers for every branch, the growth condition, invariants, errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asrc_ros.core.params.errors import InputError, ParameterError
from asrc_ros.core.laws.asrc import GAMMA_MAX, THETA_HAT_MAX, AsrcLaw, AsrcParams
from asrc_ros.core.laws.asmc import K_MAX, AsmcLaw, AsmcParams
from asrc_ros.core.laws.base import Branch, make_law
from asrc_ros.core.laws.pid import PidLaw, PidParams

DT = 0.02


def close(a, b, tol=1e-12):
    np.testing.assert_allclose(a, b, rtol=tol, atol=tol)


# ------------------------------------------------------------------------------ ASRC branches

class TestAsrcGrow:
    """e = (0.3, 0.4), e_dot = (0.3, 0): e^T e_dot = 0.09 > 0, ||e_f|| = sqrt(0.52) >= 0.5."""

    e, e_dot = [0.3, 0.4], [0.3, 0.0]
    norm_e_f = math.sqrt(0.6 ** 2 + 0.4 ** 2)            # e_f = e_dot + e = (0.6, 0.4)
    norm_xi = math.sqrt(0.09 + 0.16 + 0.09)

    def test_input(self):
        law = AsrcLaw()
        tau = law.step(self.e, self.e_dot, DT)
        rho = 20 + 20 * self.norm_xi + 20                    # eq. (rho1)
        unit = np.array([0.6, 0.4]) / self.norm_e_f
        close(tau, -np.array(self.e) - np.array([0.6, 0.4]) - rho * unit)   # eq. (input)
        close(law.state.rho_hat, rho)

    def test_gains_grow(self):
        law = AsrcLaw()
        law.step(self.e, self.e_dot, DT)
        s = law.state
        assert s.branch is Branch.GROW
        assert s.triggers == (True, False, False)
        close(s.theta_hat, [20 + DT * 10 * self.norm_e_f,                       # eq. (gain 13)
                            20 + DT * 10 * self.norm_xi * self.norm_e_f])
        close(s.gamma, 20 + DT * 10 * self.norm_e_f)                             # eq. (gain 223)


class TestAsrcDecay:
    """e = (0.6, 0.4), e_dot = (-0.2, 0.1): e^T e_dot = -0.08, e_f = (0.4, 0.5), ||e_f|| >= 0.5."""

    e, e_dot = [0.6, 0.4], [-0.2, 0.1]
    norm_e_f = math.sqrt(0.41)
    norm_xi = math.sqrt(0.57)

    def test_special_case_decays_with_xi_cubed(self):
        law = AsrcLaw()
        law.step(self.e, self.e_dot, DT)
        s = law.state
        assert s.branch is Branch.DECAY and not s.clipped
        close(s.theta_hat, [20 - DT * 10 * self.norm_e_f,
                            20 - DT * 10 * self.norm_xi * self.norm_e_f])
        close(s.gamma, 20 - DT * 10 * 10 * self.norm_xi ** 3)                    # eq. (gain 223)

    def test_general_case_decays_with_xi_to_the_fourth(self):
        law = AsrcLaw(AsrcParams(structure='general'))
        tau = law.step(self.e, self.e_dot, DT)
        s = law.state
        rho = 20 + 20 * self.norm_xi + 20 * self.norm_xi ** 2 + 20               # eq. (rho)
        close(tau, -np.array(self.e) - np.array([0.4, 0.5])
              - rho * np.array([0.4, 0.5]) / self.norm_e_f)
        close(s.theta_hat, [20 - DT * 10 * self.norm_e_f,                        # eq. (gain 11)
                            20 - DT * 10 * self.norm_xi * self.norm_e_f,
                            20 - DT * 10 * self.norm_xi ** 2 * self.norm_e_f])
        close(s.gamma, 20 - DT * 10 * 10 * self.norm_xi ** 4)                    # eq. (gain 222)


def test_inside_boundary_gains_hold_and_input_is_linear():
    # e_f = (0.4, -0.1): ||e_f|| = 0.412 < varpi = 0.5, eq. (gain 23); delta_tau = rho e_f / varpi
    law = AsrcLaw()
    e, e_dot = [0.1, -0.2], [0.3, 0.1]
    tau = law.step(e, e_dot, DT)
    norm_xi = math.sqrt(0.01 + 0.04 + 0.09 + 0.01)
    rho = 40 + 20 * norm_xi
    close(tau, [-0.1 - 0.4 - rho * 0.4 / 0.5, 0.2 + 0.1 + rho * 0.1 / 0.5])
    assert law.state.branch is Branch.HOLD
    assert law.state.theta_hat == [20.0, 20.0] and law.state.gamma == 20.0


@pytest.mark.parametrize('part', ['e_dot_e', 'theta', 'gamma'])
def test_each_part_of_the_growth_condition_alone_triggers_growth(part):
    law = AsrcLaw()
    e, e_dot = TestAsrcDecay.e, TestAsrcDecay.e_dot          # e^T e_dot < 0: decay by default
    if part == 'e_dot_e':
        e_dot = [0.2, 0.1]                                   # e^T e_dot = 0.16 > 0
    elif part == 'theta':
        law.state.theta_hat = [20.0, 0.0]
    else:
        law.state.gamma = law.params.beta
    before = list(law.state.theta_hat), law.state.gamma
    law.step(e, e_dot, DT)
    s = law.state
    assert s.branch is Branch.GROW
    assert s.triggers == (part == 'e_dot_e', part == 'theta', part == 'gamma')
    assert all(a > b for a, b in zip(s.theta_hat, before[0]))
    assert s.gamma > before[1]


def test_decreasing_step_stops_on_the_bounds_then_regrows():
    law = AsrcLaw()
    law.state.theta_hat = [0.05, 20.0]        # a decay step of 0.128 would cross 0
    law.state.gamma = 0.5                     # a decay step of 0.861 would cross beta
    law.step(TestAsrcDecay.e, TestAsrcDecay.e_dot, DT)
    s = law.state
    assert s.clipped and s.branch is Branch.DECAY
    assert s.theta_hat[0] == 0.0 and s.gamma == 0.1                       # eq. (low bound)
    law.step(TestAsrcDecay.e, TestAsrcDecay.e_dot, DT)
    assert law.state.branch is Branch.GROW
    assert law.state.triggers == (False, True, True)


def test_delta_tau_is_continuous_across_the_boundary():
    law = AsrcLaw()
    direction = np.array([0.6, 0.8])
    taus = []
    for scale in (1 - 1e-9, 1 + 1e-9):
        law.reset()
        e_f = 0.5 * scale * direction                         # e = 0, so e_f = e_dot
        taus.append(np.array(law.step([0.0, 0.0], list(e_f), DT)))
    assert np.max(np.abs(taus[0] - taus[1])) < 1e-6


def test_full_gain_matrices():
    G = [[2.0, 0.5], [0.5, 1.0]]
    Om = [3.0, 2.0]                                          # diagonal
    law = AsrcLaw(AsrcParams(G=G, Omega=Om, varpi=10.0))
    e, e_dot = [0.1, -0.2], [0.05, 0.02]
    tau = law.step(e, e_dot, DT)
    e_f = np.array(e_dot) + np.diag(Om) @ e
    xi = math.hypot(*e, *e_dot)
    rho = 40 + 20 * xi
    close(tau, -np.array(e) - np.array(G) @ e_f - rho * e_f / 10.0)


def test_reset_restores_initial_gains():
    law = AsrcLaw(AsrcParams(theta_hat0=[3.0, 4.0], gamma0=5.0))
    for _ in range(10):
        law.step([0.5, 0.5], [1.0, 1.0], DT)
    assert law.state.theta_hat != [3.0, 4.0]
    law.reset()
    assert law.state.theta_hat == [3.0, 4.0] and law.state.gamma == 5.0


# ------------------------------------------------------------------------------ invariants

samples = st.lists(
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-20, 20), st.floats(-20, 20),
              st.floats(1e-4, 0.1)),
    min_size=1, max_size=60)
#: errors far outside anything a robot shows, for the projection's upper bounds
huge = st.lists(
    st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.floats(-1e6, 1e6),
              st.floats(-1e6, 1e6), st.floats(1e-4, 1.0)),
    min_size=1, max_size=40)


@settings(max_examples=200, deadline=None)
@given(samples, st.sampled_from(['special', 'general']), st.floats(0.01, 2.0),
       st.floats(0.01, 50.0), st.floats(0.01, 100.0))
def test_asrc_invariants_hold_after_every_sample(seq, structure, varpi, beta, varsigma):
    law = AsrcLaw(AsrcParams(structure=structure, varpi=varpi, beta=beta, varsigma=varsigma,
                             gamma0=beta + 1.0, theta_hat0=0.5))
    for er, el, vr, vl, dt in seq:
        tau = law.step([er, el], [vr, vl], dt)
        s = law.state
        assert all(t >= 0.0 for t in s.theta_hat)                 # eq. (low bound)
        assert s.gamma >= beta
        assert all(t <= THETA_HAT_MAX for t in s.theta_hat)        # projection
        assert s.gamma <= GAMMA_MAX
        assert all(math.isfinite(x) for x in tau)
        if s.branch is Branch.HOLD:
            assert s.norm_e_f < varpi


@settings(max_examples=200, deadline=None)
@given(samples, st.floats(0.01, 5.0), st.floats(0.01, 50.0))
def test_asmc_gain_never_below_beta(seq, epsilon, beta):
    law = AsmcLaw(AsmcParams(epsilon=epsilon, beta=beta, K0=beta + 0.5, K_bar=100.0))
    for er, el, vr, vl, dt in seq:
        tau = law.step([er, el], [vr, vl], dt)
        assert law.state.K >= beta
        assert all(math.isfinite(x) for x in tau)


@settings(max_examples=200, deadline=None)
@given(huge, st.sampled_from(['special', 'general']))
def test_no_input_drives_the_gains_past_their_bounds(seq, structure):
    asrc = AsrcLaw(AsrcParams(structure=structure))
    asmc = AsmcLaw()
    for er, el, vr, vl, dt in seq:
        for law in (asrc, asmc):
            tau = law.step([er, el], [vr, vl], dt)
            assert all(math.isfinite(x) for x in tau)
        assert all(0.0 <= t <= THETA_HAT_MAX for t in asrc.state.theta_hat)
        assert 0.1 <= asrc.state.gamma <= GAMMA_MAX
        assert 0.1 <= asmc.state.K <= K_MAX


# ------------------------------------------------------------------------------ projection

def test_a_growing_step_stops_on_the_upper_bounds():
    law = AsrcLaw(AsrcParams(theta_hat_max=[20.1, 25.0], gamma_max=20.05))
    e, e_dot = [0.3, 0.4], [0.3, 0.0]                     # the GROW case of TestAsrcGrow
    nef = math.sqrt(0.52)
    nxi = math.sqrt(0.34)
    law.step(e, e_dot, DT)
    s = law.state
    assert s.branch is Branch.GROW and s.clipped
    # theta_hat_0 and gamma would pass their bounds (20 + 0.2 * 0.72): they stop on them;
    # theta_hat_1 grows as the law says
    assert s.theta_hat[0] == 20.1 and s.gamma == 20.05
    close(s.theta_hat[1], 20 + DT * 10 * nxi * nef)


def test_a_live_change_of_the_bounds_projects_the_gains():
    law = AsrcLaw()
    law.set_params(AsrcParams(theta_hat0=10.0, theta_hat_max=15.0, gamma0=10.0, gamma_max=12.0))
    assert law.state.theta_hat == [15.0, 15.0] and law.state.gamma == 12.0
    law.set_params(AsrcParams(beta=14.0, gamma0=15.0, gamma_max=20.0))
    assert law.state.gamma == 14.0                          # back onto [beta, gamma_max]
    asmc = AsmcLaw()
    asmc.set_params(AsmcParams(K0=20.0, K_max=30.0))
    assert asmc.state.K == 30.0


def test_asmc_stops_on_k_max():
    law = AsmcLaw(AsmcParams(K0=35.0, K_max=35.1))
    law.step([0.3, 0.4], [0.3, 0.0], DT)                   # |s| > epsilon: K grows by 0.14
    assert law.state.K == 35.1 and law.state.clipped


def test_the_default_bounds_sit_below_the_sampled_loop_stability_limit():
    # (rho_hat / varpi) T / lambda_min(M_R) < 2 at varpi = 0.5, lambda_min of the default
    # profile in command units, with ||xi|| = varpi: the defaults use about half of it
    from asrc_ros.core.plants.pioneer3 import Pioneer3
    plant = Pioneer3()
    from asrc_ros.core.params.paper import COMMAND_UNITS_PER_NM
    lam = (plant.k1 - abs(plant.k2)) * COMMAND_UNITS_PER_NM
    assert lam == pytest.approx(14.0, abs=0.05)
    limit = 2.0 * lam * 0.5 / DT
    rho_special = THETA_HAT_MAX + GAMMA_MAX + THETA_HAT_MAX * 0.5
    rho_general = rho_special + THETA_HAT_MAX * 0.25
    assert 0.4 * limit < rho_special < rho_general < 0.55 * limit
    # and the paper's ASMC and ASRC gains stay far below them (largest in the 60 s runs)
    assert 92.6 < THETA_HAT_MAX and 38.3 < GAMMA_MAX and 194.7 < K_MAX


# ------------------------------------------------------------------------------ ASMC

def test_asmc_grows_outside_and_decays_inside_epsilon():
    law = AsmcLaw()
    u = law.step([0.3, 0.4], [0.3, 0.0], DT)                  # s = (0.6, 0.4), |s| > 0.5
    ns = math.sqrt(0.52)
    close(u, -35.0 * np.array([0.6, 0.4]) / ns)
    close(law.state.K, 35.0 + DT * 10 * ns)                   # eq. (asmc 1)
    assert law.state.branch is Branch.GROW
    law.reset()
    u = law.step([0.1, 0.0], [0.1, 0.1], DT)                  # s = (0.2, 0.1), |s| < 0.5
    ns = math.sqrt(0.05)
    close(u, -35.0 * np.array([0.2, 0.1]) / 0.5)
    close(law.state.K, 35.0 - DT * 10 * ns)
    assert law.state.branch is Branch.DECAY


def test_asmc_floor_branch_grows_at_beta():
    law = AsmcLaw()
    law.state.K = 0.1                                         # K <= beta
    law.step([0.1, 0.0], [0.1, 0.1], DT)
    assert law.state.branch is Branch.FLOOR
    close(law.state.K, 0.1 + DT * 0.1)
    law.state.K = 0.11                                        # decay step 0.0447 would cross
    law.step([0.1, 0.0], [0.1, 0.1], DT)
    assert law.state.K == 0.1 and law.state.clipped


# ------------------------------------------------------------------------------ PID

def test_pid_known_answer_and_integral():
    law = PidLaw(PidParams(kp=2.0, ki=1.0, kd=0.5, i_clamp=100.0))
    tau = law.step([0.1, -0.2], [0.4, 0.0], 0.1)
    close(tau, [-(0.2 + 0.01 + 0.2), -(-0.4 - 0.02)])
    close(law.state.integral, [0.01, -0.02])


def test_pid_anti_windup_clamps_the_integral_term():
    law = PidLaw(PidParams(kp=0.0, ki=10.0, kd=0.0, i_clamp=5.0))
    for _ in range(100):
        tau = law.step([1.0, -1.0], [0.0, 0.0], 0.1)
    close(tau, [-5.0, 5.0])


def test_pid_conditional_integration_when_saturated():
    law = PidLaw(PidParams(kp=100.0, ki=1.0, kd=0.0, i_clamp=1e5, torque_limit=10.0))
    for _ in range(50):
        law.step([1.0, 0.0], [0.0, 0.0], 0.1)                 # output -100: far past the limit
    assert law.state.integral[0] == 0.0 and law.state.saturated


# ------------------------------------------------------------------------------ errors

@pytest.mark.parametrize('kwargs, name, fragment', [
    ({'varpi': 0.0}, 'varpi', 'must be in [0.001, 10]'),
    ({'varpi': 1e308}, 'varpi', 'must be in [0.001, 10]'),
    ({'varpi': 1e-308}, 'varpi', 'must be in [0.001, 10]'),
    ({'beta': 1e-308}, 'beta', 'must be in [1e-06, 1000]'),
    ({'gamma0': 1e308}, 'gamma0', 'must be in [1e-06, 10000]'),
    ({'gamma0': 150.0}, 'gamma0', 'gamma_max = 100'),
    ({'theta_hat0': [20.0, 200.0]}, 'theta_hat0', 'theta_hat_max'),
    ({'G': [1e308]}, 'G', 'eigenvalues must be in [0.001, 10000]'),
    ({'varpi': math.nan}, 'varpi', 'finite'),
    ({'gamma0': 0.1}, 'gamma0', 'beta'),
    ({'theta_hat0': [20.0, 0.0]}, 'theta_hat0', 'every entry must be in [1e-06, 10000]'),
    ({'theta_hat0': [1.0, 2.0, 3.0]}, 'theta_hat0', '2 entries'),
    ({'alpha': [-1.0]}, 'alpha', 'every entry must be in [1e-06, 10000]'),
    ({'G': [[1.0, 2.0], [2.0, 1.0]]}, 'G', 'positive definite'),
    ({'G': [[1.0, 0.3], [0.0, 1.0]]}, 'G', 'symmetric'),
    ({'Omega': [1.0, 2.0, 3.0]}, 'Omega', 'entries'),
    ({'structure': 'other'}, 'structure', 'special'),
    ({'beta': 'x'}, 'beta', 'number'),
])
def test_asrc_bad_parameter_names_value_and_constraint(kwargs, name, fragment):
    with pytest.raises(ParameterError) as info:
        AsrcParams(**kwargs)
    assert info.value.name == name
    assert fragment in str(info.value)
    assert str(info.value).startswith(f'{name} = ')


def test_asmc_and_pid_bad_parameters():
    with pytest.raises(ParameterError, match='K0'):
        AsmcParams(K0=0.05)
    with pytest.raises(ParameterError, match='epsilon'):
        AsmcParams(epsilon=-1.0)
    with pytest.raises(ParameterError, match='kp'):
        PidParams(kp=[-1.0, 1.0])
    with pytest.raises(ParameterError, match='controller'):
        make_law('lqr')


@pytest.mark.parametrize('law', [AsrcLaw(), AsmcLaw(), PidLaw()])
def test_non_finite_or_malformed_samples_are_refused_and_state_kept(law):
    before = repr(law.state)
    for e, e_dot, dt in (([math.nan, 0.0], [0.0, 0.0], DT), ([0.0, 0.0], [math.inf, 0.0], DT),
                         ([0.0], [0.0, 0.0], DT), ([0.0, 0.0], [0.0, 0.0], 0.0),
                         ([0.0, 0.0], [0.0, 0.0], math.nan)):
        with pytest.raises(InputError):
            law.step(e, e_dot, dt)
    assert repr(law.state) == before


def test_make_law_refuses_names_that_are_not_the_laws():
    law = make_law('asmc', {'K0': 40.0})
    assert isinstance(law, AsmcLaw) and law.state.K == 40.0
    # a typo, or another law's parameter, must not run on the default
    with pytest.raises(ParameterError, match="varpii = 0.01: is not a parameter of asrc.*"
                                             "did you mean 'varpi'"):
        make_law('asrc', {'varpii': 0.01})
    with pytest.raises(ParameterError, match='varpi = 0.3: is not a parameter of asmc'):
        make_law('asmc', {'K0': 40.0, 'varpi': 0.3})


# ------------------------------------------------------------------------------ signals, flags
# (each test below was written against a mutant of the law that the rest of the suite let pass)

def test_asrc_signals_by_name_are_the_gains_used_and_the_parts_of_the_condition():
    # gamma0 just above beta: a decaying sample clips gamma on eq. (low bound) (gamma only),
    # then a sample with e^T e_dot > 0 fires {e^T e_dot > 0} and {gamma <= beta}, not theta's
    law = AsrcLaw(AsrcParams(gamma0=0.10001))
    law.step([1.0, 0.0], [-0.2, 0.0], DT)          # e^T e_dot < 0, ||e_f|| = 0.8: decay
    assert law.state.branch is Branch.DECAY and law.state.gamma == 0.1
    assert law.state.clipped and 0.0 < law.state.theta_hat[0] < 20.0        # theta not clipped
    theta_used, gamma_used = list(law.state.theta_hat), law.state.gamma
    law.step([0.3, 0.4], [0.3, 0.0], DT)
    sig = dict(zip(law.signal_names(), law.signals()))
    assert list(sig) == ['theta_hat_0', 'theta_hat_1', 'gamma', 'rho_hat', 'branch',
                         'trigger_e_dot_e', 'trigger_theta', 'trigger_gamma', 'clipped']
    assert [sig['theta_hat_0'], sig['theta_hat_1'], sig['gamma']] == [*theta_used, gamma_used]
    assert sig['rho_hat'] == law.state.rho_hat and sig['branch'] == 1.0
    assert (sig['trigger_e_dot_e'], sig['trigger_theta'], sig['trigger_gamma']) == (1.0, 0.0, 1.0)
    assert sig['clipped'] == 0.0


def test_asrc_clipped_says_whether_a_bound_stopped_the_step():
    law = AsrcLaw()
    law.step([0.3, 0.4], [0.3, 0.0], DT)           # grow, far from the bounds
    assert law.state.branch is Branch.GROW and not law.state.clipped
    law.step([0.01, 0.0], [0.0, 0.0], DT)          # inside B_varpi: hold
    assert law.state.branch is Branch.HOLD and not law.state.clipped
    law = AsrcLaw(AsrcParams(gamma_max=20.001))    # gamma alone stops on its bound
    law.step([0.3, 0.4], [0.3, 0.0], DT)
    assert law.state.gamma == 20.001 and law.state.theta_hat[0] < THETA_HAT_MAX
    assert law.state.clipped


def test_asrc_a_gain_decays_below_one_without_being_zeroed():
    law = AsrcLaw(AsrcParams(theta_hat0=[0.5, 0.5]))
    law.step([1.0, 0.0], [-0.2, 0.0], 1e-4)        # a small decaying step
    assert 0.4 < law.state.theta_hat[0] < 0.5 and 0.4 < law.state.theta_hat[1] < 0.5


def test_asmc_on_the_boundary_holds_k_and_counts_as_growth():
    # ||s|| = epsilon exactly: sgn(||s|| - epsilon) = 0, K_dot = 0 (eq. asmc 1)
    law = AsmcLaw()
    law.step([0.0, 0.0], [0.5, 0.0], DT)
    assert law.state.K == 35.0 and law.state.branch is Branch.GROW
    assert law.state.norm_s == 0.5 and not law.state.clipped
    assert dict(zip(law.signal_names(), law.signals())) == {'K': 35.0, 'branch': 1.0,
                                                            'clipped': 0.0}


@pytest.mark.parametrize('law, big', [(AsrcLaw(), '1e+300'), (PidLaw(), '1e+307')])
def test_an_overflowing_input_names_the_sample(law, big):
    # (ASMC's input is bounded by K whatever the error: it cannot overflow)
    msg = re.escape(f'e = [{big}, 0.0], e_dot = [{big}, 2.0]: too large')
    with pytest.raises(InputError, match=msg):
        law.step([float(big), 0.0], [float(big), 2.0], DT)


def test_pid_signals_norms_and_unsaturated_flags():
    law = PidLaw(PidParams(kp=2.0, ki=1.0, kd=0.5, i_clamp=100.0))
    law.step([0.3, -0.4], [1.2, 0.0], 0.1)
    assert not law.state.saturated
    assert law.state.norm_xi == pytest.approx(math.sqrt(0.09 + 0.16 + 1.44), rel=1e-15)
    close(law.e_f, [1.5, -0.4])                        # e_dot + e
    assert list(zip(law.signal_names(), law.signals())) == [
        ('integral_0', pytest.approx(0.03)), ('integral_1', pytest.approx(-0.04)),
        ('branch', float(Branch.NONE)), ('clipped', 0.0)]


def test_pid_clamps_the_integral_term_for_a_gain_below_one():
    law = PidLaw(PidParams(kp=0.0, ki=0.5, kd=0.0, i_clamp=1.0))   # |ki * integral| <= 1
    for _ in range(100):
        tau = law.step([1.0, -1.0], [0.0, 0.0], 0.1)
    close(tau, [-1.0, 1.0])


def test_pid_output_exactly_at_the_limit_is_not_saturated():
    law = PidLaw(PidParams(kp=10.0, ki=0.0, kd=0.0, torque_limit=10.0))
    tau = law.step([1.0, 0.0], [0.0, 0.0], 0.1)
    assert tau[0] == -10.0 and not law.state.saturated


def test_pid_saturated_keeps_the_old_integral_and_recomputes_the_output():
    law = PidLaw(PidParams(kp=100.0, ki=1.0, kd=2.0, i_clamp=1e5, torque_limit=10.0))
    law.step([0.01, 0.0], [0.5, 0.0], 0.1)               # -(1 + 0.001 + 1): inside the limit
    assert not law.state.saturated and law.state.integral[0] == pytest.approx(0.001)
    tau = law.step([2.0, 0.0], [0.5, 0.0], 0.1)          # -(200 + ...): pushes further out
    assert law.state.saturated and law.state.integral[0] == pytest.approx(0.001)
    assert tau[0] == pytest.approx(-(200.0 + 0.001 + 1.0), rel=1e-15)
    # a small positive output past a small limit, e < 0: the integral would push it further
    law = PidLaw(PidParams(kp=10.0, ki=1.0, kd=0.0, i_clamp=1e5, torque_limit=0.5))
    law.step([-0.08, 0.0], [0.0, 0.0], 0.1)              # u = 0.8 + 0.008 > 0.5
    assert law.state.saturated and law.state.integral[0] == 0.0
