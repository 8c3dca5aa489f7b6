"""
The headless closed loop of the wheeled robot, compiled: what ``asrc_run`` and every sweep run.

The loop of :func:`asrc_ros.core.experiment.run`, sample for sample, in one numba kernel: the
encoders (:func:`~asrc_ros.core.encoders._encoder_read`), the law
(:func:`~asrc_ros.core.laws._asrc_update`, ``_asmc_update``, ``_pid_update``), the
session's regular path (stamps one period apart, the errors, the torque limit, the units)
and the plant (:func:`~asrc_ros.core.plant._integrate` between payload changes). Every
equation is the one the Python path runs: the same functions, compiled
(:mod:`asrc_ros.core.kernels`); this module only schedules them. What is not an equation is
prepared in Python beforehand from the same objects: the session's sample times, the
reference at those times (the trajectory's own ``sample``), the payload schedule (the plant's
own ``_switch_payload``).

It covers the regular run only. Whenever the session would do anything else (re-anchor on a
joint jump, refuse a sample, a non-finite torque or plant state, encoder history beyond its
buffer), the kernel stops and :func:`run_fast` returns None: the caller runs the Python path,
which handles every case. A test compares both paths on both laws and several profiles.

The loop is lane-shaped: one call runs several runs side by side (:func:`run_fast_many`, what
a sweep's chunks use), each in its own lane with its own parameters, and ``asrc_run`` is one
lane. Side by side, the plant's substeps of :data:`LANES` lanes run at once in the fast
forms of :func:`~asrc_ros.core.plant._substep` (the friction's saturated branch as a select,
the heading's half-turn by its series), which the compiler vectorizes; a lane where those do
not hold in a period, or whose payload changes within it, steps that period through
``_integrate`` as it would alone. Every lane's record is the one it records alone, bit for
bit (a test runs eleven profiles both ways).
"""

from __future__ import annotations

import math

import numpy as np

from .encoders import _encoder_read
from .kernels import Kernel
from .laws import (LAWS, AsmcLaw, AsrcLaw, PidLaw, _asmc_update, _asrc_update, _error_norms,
                   _filtered_error, _pid_update)
from .plant import (_SERIES_HALF, Pioneer3, _accel, _friction, _half_turn, _half_turn_series,
                    _integrate, _saturated_friction, _substep, _wheel_friction)

__all__ = ['run_fast', 'run_fast_many', 'eligible', 'LOOP', 'LANES']

#: the laws this loop runs (each law's ``COMPILED`` branch of :func:`_loop`); the others take
#: the Python loop
_LAW_CODE = {kind: cls.COMPILED for kind, cls in LAWS.items() if cls.COMPILED is not None}


#: runs at once through the plant's vector path (a compile-time constant, so that LLVM can
#: prove the lanes' rows apart and vectorize the substeps over them; AVX2 takes 4 a step)
LANES = 8
#: the rows of the vector path's lane state: the substep's state (_substep's st), its
#: per-lane parameters (prm without h), the period's slowest stage and largest half-turn
_ST, _PRM, _SLOW, _HALF, _ROWS = 0, 15, 35, 36, 37


def _loop(n, n_lanes, vector, T, period_s, gap, t_seq, n_sub, h, hist_len, law, jump, qd,
          qd_dot, kappa, lim_cmd, G, Omega, varpi, alpha, alpha3, varsigma, beta, theta_max,
          gamma_max, n_theta, xi_power, theta0, gamma0, K_bar, K_max, epsilon, K0, kp, ki, kd,
          i_clamp, pid_limit, per_rad, window, lim_nm, slip_ratio, slip_per_nm, slip_max, a_r,
          a_l, om_r, om_l, cv, fs, inv_vs, inv_ve, r, b, d, sw_t, st_m11, st_m12, st_fc,
          st_sat, st_mass, st_on, st_px, n_law, n_cols, cols, tables, status):
    """
    Run ``n`` samples of ``n_lanes`` runs side by side into ``tables``.

    ``law`` and every argument after it have one entry per lane (a run's own parameters, its
    reference, its payload schedule; ``tables[lane]`` its record); the sample times, the
    period and the plant's substeps are the lanes' common ones. Each lane is the loop of one
    run, in the order it would run alone: its encoders, its session's regular path, its law,
    its record, then the plant's step. ``vector`` runs the plant's substeps of up to
    :data:`LANES` lanes at once in the fast forms of :func:`~asrc_ros.core.plant._substep`;
    a lane where they do not hold in a period (a wheel rate near zero, a sharp turn) or
    whose payload changes within it steps that period by ``_integrate``, as alone. Writes
    ``status[lane]``: -1, or the sample where that lane's regular path ends (it stops there).

    A sample's columns: the controller's base signals (21), the law's (``n_law``), the
    session's (6), the plant's (12), as :class:`~asrc_ros.core.session.ControlSession` and
    :class:`~asrc_ros.core.plant.Pioneer3` name them; ``tables[lane]`` keeps the first
    ``n_cols[lane]`` of them that ``cols[lane]`` lists (all, or what a sweep's metrics read:
    a third of the memory to write and read back).
    """
    L = n_lanes
    hist_t = np.zeros((L, hist_len))
    hist_c = np.zeros((L, hist_len * 2), dtype=np.int64)
    start = np.zeros(L, dtype=np.int64)
    count = np.zeros(L, dtype=np.int64)
    rates = np.zeros((L, 2))
    q_meas = np.zeros((L, 2))
    q_prev = np.zeros((L, 2))
    qdot_prev = np.zeros((L, 2))
    q_true = np.zeros((L, 2))
    tau = np.zeros((L, 2))
    e_f = np.zeros((L, 2))
    theta = theta0.copy()
    integral = np.zeros((L, 2))
    gamma, K = gamma0.copy(), K0.copy()
    wr, wl, x, y, phi, tp = (np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L),
                             np.zeros(L))
    slip_r, slip_l = np.zeros(L), np.zeros(L)
    c_phi, s_phi = np.ones(L), np.zeros(L)
    u_r, u_l, gr, gl = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    j = np.zeros(L, dtype=np.int64)          # each lane's payload state
    live = np.ones(L, dtype=np.bool_)
    # the helpers' outputs, one lane at a time: a lane's inputs go in as tuples of its values
    # and its outputs come out here, so that no sample makes a view of a lane's rows (numba
    # counts every view's references, atomically: that took 40 % of the loop's time)
    rates_1, q_1, tau_1, e_f_1 = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
    hist_t_1, hist_c_1 = np.zeros(hist_len), np.zeros(hist_len * 2, dtype=np.int64)
    theta_1, integral_1 = np.zeros(_N_THETA), np.zeros(2)
    # the substep's constant turns of the disturbance's phase, as _integrate computes them
    h2 = 0.5 * h
    ds_r, dc_r, ds_l, dc_l = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    for ln in range(L):
        ds_r[ln], dc_r[ln] = math.sin(om_r[ln] * h2), math.cos(om_r[ln] * h2)
        ds_l[ln], dc_l[ln] = math.sin(om_l[ln] * h2), math.cos(om_l[ln] * h2)
    lanes = np.zeros(_ROWS * LANES)
    c_law = 21
    row = np.zeros(c_law + 18 + n_law.max())  # a lane's sample, every column (see cols)
    for ln in range(L):
        status[ln] = -1
    for k in range(n):
        for ln in range(L):
            if not live[ln]:
                continue
            c_sess = c_law + n_law[ln]
            c_plant = c_sess + 6
            # -- the plant's encoders, then its signals (before the step)
            rates_1[0], rates_1[1] = rates[ln, 0], rates[ln, 1]
            for i in range(hist_len):
                hist_t_1[i] = hist_t[ln, i]
                hist_c_1[2 * i], hist_c_1[2 * i + 1] = hist_c[ln, 2 * i], hist_c[ln, 2 * i + 1]
            start[ln], count[ln], full = _encoder_read(
                tp[ln], (q_true[ln, 0], q_true[ln, 1]), per_rad[ln], window[ln], hist_t_1,
                hist_c_1, start[ln], count[ln], rates_1, q_1)
            if full:
                status[ln], live[ln] = k, False
                continue
            for i in range(hist_len):
                hist_t[ln, i] = hist_t_1[i]
                hist_c[ln, 2 * i], hist_c[ln, 2 * i + 1] = hist_c_1[2 * i], hist_c_1[2 * i + 1]
            rates[ln, 0], rates[ln, 1] = rates_1[0], rates_1[1]
            q_meas[ln, 0], q_meas[ln, 1] = q_1[0], q_1[1]
            row[c_plant + 0] = q_true[ln, 0]
            row[c_plant + 1] = q_true[ln, 1]
            row[c_plant + 2] = wr[ln]
            row[c_plant + 3] = wl[ln]
            c_phi[ln], s_phi[ln] = math.cos(phi[ln]), math.sin(phi[ln])  # the period's too
            row[c_plant + 4] = x[ln] + d[ln] * c_phi[ln]
            row[c_plant + 5] = y[ln] + d[ln] * s_phi[ln]
            row[c_plant + 6] = phi[ln]
            row[c_plant + 7] = st_on[ln, j[ln]]
            row[c_plant + 8] = st_px[ln, j[ln]]
            row[c_plant + 9] = st_mass[ln, j[ln]]
            row[c_plant + 10] = slip_r[ln]
            row[c_plant + 11] = slip_l[ln]
            # -- the session's regular path: a joint jump re-anchors (not here)
            if k > 0:
                hh = 0.5e-9 * gap
                moved = 0.0
                for i in range(2):
                    m = abs(q_meas[ln, i] - q_prev[ln, i]
                            - hh * (rates[ln, i] + qdot_prev[ln, i]))
                    if m > moved:
                        moved = m
                if moved > jump[ln]:
                    status[ln], live[ln] = k, False
                    continue
            for i in range(2):
                q_prev[ln, i] = q_meas[ln, i]
                qdot_prev[ln, i] = rates[ln, i]
            e = (q_meas[ln, 0] - qd[ln, k, 0], q_meas[ln, 1] - qd[ln, k, 1])
            e_dot = (rates[ln, 0] - qd_dot[ln, k, 0], rates[ln, 1] - qd_dot[ln, k, 1])
            Om = ((Omega[ln, 0, 0], Omega[ln, 0, 1]), (Omega[ln, 1, 0], Omega[ln, 1, 1]))
            if law[ln] == 0:
                gamma_new, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, t_e, t_th, \
                    t_g, clipped = _asrc_update(
                        e, e_dot, T, (theta[ln, 0], theta[ln, 1], theta[ln, 2]), gamma[ln],
                        ((G[ln, 0, 0], G[ln, 0, 1]), (G[ln, 1, 0], G[ln, 1, 1])), Om,
                        varpi[ln], (alpha[ln, 0], alpha[ln, 1], alpha[ln, 2]), alpha3[ln],
                        varsigma[ln], beta[ln],
                        (theta_max[ln, 0], theta_max[ln, 1], theta_max[ln, 2]), gamma_max[ln],
                        n_theta[ln], xi_power[ln], tau_1, e_f_1, theta_1)
            elif law[ln] == 1:
                K_new, norm_s, norm_e, norm_xi, branch, clipped = _asmc_update(
                    e, e_dot, T, K[ln], Om, K_bar[ln], K_max[ln], epsilon[ln], beta[ln], tau_1,
                    e_f_1)
            else:
                norm_e, norm_xi, clipped = _pid_update(
                    e, e_dot, T, (integral[ln, 0], integral[ln, 1]), (kp[ln, 0], kp[ln, 1]),
                    (ki[ln, 0], ki[ln, 1]), (kd[ln, 0], kd[ln, 1]),
                    (i_clamp[ln, 0], i_clamp[ln, 1]), pid_limit[ln], tau_1, integral_1, e_f_1)
                branch = 3
            tau[ln, 0], tau[ln, 1] = tau_1[0], tau_1[1]
            e_f[ln, 0], e_f[ln, 1] = e_f_1[0], e_f_1[1]
            if not (math.isfinite(tau[ln, 0]) and math.isfinite(tau[ln, 1])):
                status[ln], live[ln] = k, False
                continue
            saturated = False
            for i in range(2):
                if abs(tau[ln, i]) > lim_cmd[ln, i]:
                    saturated = True
            if saturated:
                for i in range(2):
                    tau[ln, i] = min(max(tau[ln, i], -lim_cmd[ln, i]), lim_cmd[ln, i])
            # -- the record, in the session's order
            row[0] = t_seq[k]
            for i in range(2):
                row[1 + i] = qd[ln, k, i]
                row[3 + i] = qd_dot[ln, k, i]
                row[5 + i] = q_meas[ln, i]
                row[7 + i] = rates[ln, i]
                row[9 + i] = e[i]
                row[11 + i] = e_dot[i]
                row[13 + i] = e_f[ln, i]
                row[18 + i] = tau[ln, i]
            row[15] = norm_e
            row[16] = math.hypot(e_f[ln, 0], e_f[ln, 1])
            row[17] = norm_xi
            row[20] = math.hypot(tau[ln, 0], tau[ln, 1])
            if law[ln] == 0:
                nt = n_theta[ln]
                for i in range(nt):
                    row[c_law + i] = theta[ln, i]
                    theta[ln, i] = theta_1[i]
                row[c_law + nt] = gamma[ln]
                row[c_law + nt + 1] = rho_hat
                row[c_law + nt + 2] = branch
                row[c_law + nt + 3] = t_e
                row[c_law + nt + 4] = t_th
                row[c_law + nt + 5] = t_g
                row[c_law + nt + 6] = clipped
                gamma[ln] = gamma_new
            elif law[ln] == 1:
                row[c_law] = K[ln]
                row[c_law + 1] = branch
                row[c_law + 2] = clipped
                K[ln] = K_new
            else:
                for i in range(2):
                    integral[ln, i] = integral_1[i]
                    row[c_law + i] = integral[ln, i]
                row[c_law + 2] = branch
                row[c_law + 3] = clipped
            row[c_sess] = 1.0                       # enabled
            row[c_sess + 1] = 0.0                   # rejected samples
            row[c_sess + 2] = 0.0                   # stale
            row[c_sess + 3] = saturated
            row[c_sess + 4] = 0.0                   # skipped samples
            row[c_sess + 5] = 0.0                   # re-anchors
            for c in range(n_cols[ln]):             # the columns the lane's table keeps
                tables[ln, k, c] = row[cols[ln, c]]
            # -- the plant's step (Pioneer3.step), the command held for one period
            ur, ul = tau[ln, 0] / kappa[ln], tau[ln, 1] / kappa[ln]     # N m on the wire
            lim = lim_nm[ln]
            if abs(ur) > lim or abs(ul) > lim:                           # the motors saturate
                ur, ul = min(max(ur, -lim), lim), min(max(ul, -lim), lim)
            slip_r[ln] = min(slip_ratio[ln] + slip_per_nm[ln] * abs(ur), slip_max[ln])
            slip_l[ln] = min(slip_ratio[ln] + slip_per_nm[ln] * abs(ul), slip_max[ln])
            u_r[ln], u_l[ln] = ur, ul
            gr[ln], gl[ln] = 1.0 - slip_r[ln], 1.0 - slip_l[ln]
        if vector:
            # the lanes' state and parameters into the flat lanes (row v of lane ln at
            # v * LANES + ln), each as _integrate starts a period: the disturbance's phase and
            # the heading from the C library, u - d_s at the period's start; lanes beyond L or
            # no longer live run on zeros, and nobody takes them
            for ln in range(LANES):
                if ln < L and live[ln]:
                    t0 = tp[ln]
                    t1 = t0 + 0 * h
                    jj = j[ln]
                    lanes[(_ST + 0) * LANES + ln] = wr[ln]
                    lanes[(_ST + 1) * LANES + ln] = wl[ln]
                    lanes[(_ST + 2) * LANES + ln] = q_true[ln, 0]
                    lanes[(_ST + 3) * LANES + ln] = q_true[ln, 1]
                    lanes[(_ST + 4) * LANES + ln] = x[ln]
                    lanes[(_ST + 5) * LANES + ln] = y[ln]
                    lanes[(_ST + 6) * LANES + ln] = phi[ln]
                    # t1 is t0 (t0 >= 0): u - d_s at the start from the phase's (sin, cos)
                    s_r, c_r = math.sin(om_r[ln] * t1), math.cos(om_r[ln] * t1)
                    s_l, c_l = math.sin(om_l[ln] * t1), math.cos(om_l[ln] * t1)
                    lanes[(_ST + 7) * LANES + ln] = u_r[ln] - a_r[ln] * s_r
                    lanes[(_ST + 8) * LANES + ln] = u_l[ln] - a_l[ln] * c_l
                    lanes[(_ST + 9) * LANES + ln], lanes[(_ST + 10) * LANES + ln] = s_r, c_r
                    lanes[(_ST + 11) * LANES + ln], lanes[(_ST + 12) * LANES + ln] = s_l, c_l
                    lanes[(_ST + 13) * LANES + ln] = c_phi[ln]      # cos, sin of phi: its
                    lanes[(_ST + 14) * LANES + ln] = s_phi[ln]      # record's this sample
                    prm = (u_r[ln], u_l[ln], a_r[ln], a_l[ln], ds_r[ln], dc_r[ln], ds_l[ln],
                           dc_l[ln], st_m11[ln, jj], st_m12[ln, jj], cv[ln], st_fc[ln, jj],
                           fs[ln], inv_vs[ln], inv_ve[ln], st_sat[ln, jj], gr[ln], gl[ln], r[ln],
                           r[ln] / b[ln])
                    for v in range(20):
                        lanes[(_PRM + v) * LANES + ln] = prm[v]
                else:
                    for v in range(_ROWS):
                        lanes[v * LANES + ln] = 0.0
                lanes[_SLOW * LANES + ln], lanes[_HALF * LANES + ln] = math.inf, 0.0
            _vector_period(n_sub, h, lanes)
        rows = lanes.reshape((_ROWS, LANES))
        for ln in range(L):
            if not live[ln]:
                continue
            t0 = tp[ln]
            jj = j[ln]
            if vector and ln < LANES and rows[_SLOW, ln] > st_sat[ln, jj] \
                    and rows[_HALF, ln] < _SERIES_HALF \
                    and t0 + (n_sub - 1) * h < sw_t[ln, jj] - 1e-9:
                wr[ln], wl[ln] = rows[_ST + 0, ln], rows[_ST + 1, ln]
                qr, ql = rows[_ST + 2, ln], rows[_ST + 3, ln]
                x[ln], y[ln], phi[ln] = rows[_ST + 4, ln], rows[_ST + 5, ln], \
                    rows[_ST + 6, ln]
            else:
                ur, ul = u_r[ln], u_l[ln]
                pr1 = ur - a_r[ln] * math.sin(om_r[ln] * t0)
                pl1 = ul - a_l[ln] * math.cos(om_l[ln] * t0)
                qr, ql = q_true[ln, 0], q_true[ln, 1]
                i = 0
                while i < n_sub:
                    kk = n_sub
                    if t0 + (n_sub - 1) * h >= sw_t[ln, jj] - 1e-9:
                        kk = i
                        while t0 + kk * h < sw_t[ln, jj] - 1e-9:
                            kk += 1
                    if kk > i:
                        wr[ln], wl[ln], qr, ql, x[ln], y[ln], phi[ln], pr1, pl1 = _integrate(
                            i, kk, t0, h, wr[ln], wl[ln], qr, ql, x[ln], y[ln], phi[ln], pr1,
                            pl1, ur, ul, a_r[ln], a_l[ln], om_r[ln], om_l[ln],
                            st_m11[ln, jj], st_m12[ln, jj], cv[ln], st_fc[ln, jj], fs[ln],
                            inv_vs[ln], inv_ve[ln], st_sat[ln, jj], gr[ln], gl[ln], r[ln],
                            b[ln])
                    if kk < n_sub:
                        while t0 + kk * h >= sw_t[ln, jj] - 1e-9:
                            jj += 1
                    i = kk
            tp[ln] = t0 + period_s
            while tp[ln] >= sw_t[ln, jj] - 1e-9:
                jj += 1
            j[ln] = jj
            if not (math.isfinite(qr) and math.isfinite(ql) and math.isfinite(wr[ln]) and
                    math.isfinite(wl[ln]) and math.isfinite(x[ln]) and
                    math.isfinite(y[ln]) and math.isfinite(phi[ln])):
                status[ln], live[ln] = k, False
                continue
            q_true[ln, 0], q_true[ln, 1] = qr, ql


def _vector_period(n_sub, h, lanes):
    """
    One period of the plant's substeps for :data:`LANES` lanes at once, in ``lanes``.

    The lanes as :func:`_loop` loaded them (flat: row ``v`` of lane ``ln`` at ``v * LANES +
    ln``, offsets the compiler knows, so that it vectorizes over the lanes) run
    :func:`~asrc_ros.core.plant._substep` in its fast forms; the caller takes a lane's result
    only where those held throughout (``lanes[_SLOW]`` above the saturation speed,
    ``lanes[_HALF]`` below ``_SERIES_HALF``). Compiled on its own, with one array in (each
    array a call passes counts a reference).
    """
    for _ in range(n_sub):
        for ln in range(LANES):              # vectorized: straight-line code and selects
            st = (lanes[0 * LANES + ln], lanes[1 * LANES + ln], lanes[2 * LANES + ln],
                  lanes[3 * LANES + ln], lanes[4 * LANES + ln], lanes[5 * LANES + ln],
                  lanes[6 * LANES + ln], lanes[7 * LANES + ln], lanes[8 * LANES + ln],
                  lanes[9 * LANES + ln], lanes[10 * LANES + ln], lanes[11 * LANES + ln],
                  lanes[12 * LANES + ln], lanes[13 * LANES + ln], lanes[14 * LANES + ln])
            prm = (h, lanes[15 * LANES + ln], lanes[16 * LANES + ln], lanes[17 * LANES + ln],
                   lanes[18 * LANES + ln], lanes[19 * LANES + ln], lanes[20 * LANES + ln],
                   lanes[21 * LANES + ln], lanes[22 * LANES + ln], lanes[23 * LANES + ln],
                   lanes[24 * LANES + ln], lanes[25 * LANES + ln], lanes[26 * LANES + ln],
                   lanes[27 * LANES + ln], lanes[28 * LANES + ln], lanes[29 * LANES + ln],
                   lanes[30 * LANES + ln], lanes[31 * LANES + ln], lanes[32 * LANES + ln],
                   lanes[33 * LANES + ln], lanes[34 * LANES + ln])
            st, slowest, half = _substep(st, prm, _saturated_friction, _half_turn_series)
            (lanes[0 * LANES + ln], lanes[1 * LANES + ln], lanes[2 * LANES + ln],
             lanes[3 * LANES + ln], lanes[4 * LANES + ln], lanes[5 * LANES + ln],
             lanes[6 * LANES + ln], lanes[7 * LANES + ln], lanes[8 * LANES + ln],
             lanes[9 * LANES + ln], lanes[10 * LANES + ln], lanes[11 * LANES + ln],
             lanes[12 * LANES + ln], lanes[13 * LANES + ln], lanes[14 * LANES + ln]) = st
            lanes[_SLOW * LANES + ln] = min(lanes[_SLOW * LANES + ln], slowest)
            lanes[_HALF * LANES + ln] = max(lanes[_HALF * LANES + ln], half)


#: the compiled loop (plain Python without numba: correct, slow; the caller does not use it)
LOOP = Kernel(_loop, helpers=(_friction, _saturated_friction, _wheel_friction, _accel,
                              _half_turn_series, _half_turn, _substep, _integrate, _encoder_read,
                              _filtered_error, _error_norms, _asrc_update, _asmc_update,
                              _pid_update, _vector_period),
              outline=(_integrate, _vector_period))     # 31 arguments; vectorized


def eligible(session, plant) -> bool:
    """Whether :func:`run_fast` can run this loop: the robot, a relative trajectory, numba."""
    from .references import Reference
    ref = session.controller.reference
    return (LOOP.compiled and type(plant) is Pioneer3 and plant.t == 0.0
            and not plant.params.velocity_coupling
            and session.law.kind in _LAW_CODE
            and session.config.session.joints == session.config.session.law_joints
            == tuple(plant.joints)
            and isinstance(ref, Reference) and ref.relative
            and not hasattr(ref.trajectory, 'start_at')
            and session.period_ns <= session._gap_ns and plant.q == [0.0, 0.0]
            and plant.w == [0.0, 0.0])


def _reference(trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the trajectory at every ``t``: by arrays when its ``sample`` takes them."""
    try:
        qd, qd_dot, _ = trajectory.sample(t)
        qd = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), t.shape)
                              for v in qd])
        qd_dot = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), t.shape)
                                  for v in qd_dot])
        if qd.shape == (len(t), 2) and qd_dot.shape == (len(t), 2):
            return qd, qd_dot
    except (TypeError, ValueError):
        pass
    rows = [trajectory.sample(float(x)) for x in t]
    qd = np.array([r[0] for r in rows], dtype=float)
    return qd, np.array([r[1] for r in rows], dtype=float)


def _payload_schedule(params, duration: float):
    """Return each payload state in turn (the plant's own schedule) until ``duration``."""
    scratch = Pioneer3(params)
    thresholds, states = [], []

    def state():
        px = scratch.payload_x
        return (scratch._minv[0], scratch._minv[1], scratch._coulomb, scratch._w_sat,
                scratch.mass.m, float(scratch.payload_on), math.nan if px is None else px)
    states.append(state())
    while scratch._next_switch <= duration + 1.0:
        thresholds.append(scratch._next_switch)
        scratch._switch_payload()
        states.append(state())
    thresholds.append(math.inf)
    cols = [np.array(c, dtype=float) for c in zip(*states)]
    return np.array(thresholds, dtype=float), cols


def _matrix(m) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(m, dtype=float).reshape(2, 2))


#: the longest law state a lane holds (ASRC's theta_hat: 1, ||xi||, ||xi||^2)
_N_THETA = 3
#: a lane's inputs in the order of :func:`_loop`'s arguments after ``law``, and their kinds:
#: 'i' an integer, 'f' a float, 'a' an array, 's' a payload schedule, 'c' the columns kept
#: (both padded per lane)
_LANE = (('law', 'i'), ('jump', 'f'), ('qd', 'a'), ('qd_dot', 'a'), ('kappa', 'f'),
         ('lim_cmd', 'a'), ('G', 'a'), ('Omega', 'a'), ('varpi', 'f'), ('alpha', 'a'),
         ('alpha3', 'f'), ('varsigma', 'f'), ('beta', 'f'), ('theta_max', 'a'),
         ('gamma_max', 'f'), ('n_theta', 'i'), ('xi_power', 'i'), ('theta0', 'a'),
         ('gamma0', 'f'), ('K_bar', 'f'), ('K_max', 'f'), ('epsilon', 'f'), ('K0', 'f'),
         ('kp', 'a'), ('ki', 'a'), ('kd', 'a'), ('i_clamp', 'a'), ('pid_limit', 'f'),
         ('per_rad', 'f'), ('window', 'f'), ('lim_nm', 'f'), ('slip_ratio', 'f'),
         ('slip_per_nm', 'f'), ('slip_max', 'f'), ('a_r', 'f'), ('a_l', 'f'), ('om_r', 'f'),
         ('om_l', 'f'), ('cv', 'f'), ('fs', 'f'), ('inv_vs', 'f'), ('inv_ve', 'f'), ('r', 'f'),
         ('b', 'f'), ('d', 'f'), ('sw_t', 's'), ('st_m11', 's'), ('st_m12', 's'),
         ('st_fc', 's'), ('st_sat', 's'), ('st_mass', 's'), ('st_on', 's'), ('st_px', 's'),
         ('n_law', 'i'), ('n_cols', 'i'), ('cols', 'c'))


def _padded(values, size: int) -> np.ndarray:
    out = np.zeros(size)
    out[:len(values)] = values
    return out


def _lane(session, plant, n: int, columns=None) -> tuple[dict, tuple]:
    """
    Return one run's inputs to :func:`_loop` (a lane) and what the lanes of a call share.

    ``session`` and ``plant`` are fresh (as :func:`~asrc_ros.core.experiment.run` builds
    them); the lane's table has the columns ``session.signal_names + plant.SIGNALS``, or of
    those the ones named in ``columns``, in that order.
    """
    names = session.signal_names + plant.SIGNALS
    keep = set(names if columns is None else columns)
    cols = np.array([i for i, name in enumerate(names) if name in keep], dtype=np.int64)
    cfg = session.config
    a, m, pd = cfg.laws[AsrcLaw.kind], cfg.laws[AsmcLaw.kind], cfg.laws[PidLaw.kind]
    p = plant.params
    period = session.period
    # the session's sample times: each the last plus the stamp gap, as on_sample adds them
    # (np.add.accumulate adds in order, so the same floats as that loop)
    t_seq = np.zeros(n)
    np.add.accumulate(np.full(n - 1, session.period_ns / 1e9), out=t_seq[1:])
    qd, qd_dot = _reference(session.controller.reference.trajectory, t_seq)
    sw_t, (m11, m12, fc, sat, mass, on, px) = _payload_schedule(p, n * period)
    n_sub = max(1, math.ceil(period / (1.0 / p.integration_rate_hz) - 1e-9))
    law = session.law
    asrc = law.kind == AsrcLaw.kind
    f = 2.0 * math.pi
    lane = dict(
        law=_LAW_CODE[law.kind], jump=cfg.session.max_joint_jump, qd=qd, qd_dot=qd_dot,
        kappa=session.controller.units_per_nm, lim_cmd=np.array(session.controller.limits,
                                                                dtype=float),
        G=_matrix(a.G), Omega=_matrix(a.Omega if asrc else m.Omega), varpi=a.varpi,
        alpha=_padded(a.alpha, _N_THETA), alpha3=a.alpha3, varsigma=a.varsigma,
        beta=a.beta if asrc else m.beta, theta_max=_padded(a.theta_hat_max, _N_THETA),
        gamma_max=a.gamma_max, n_theta=a.n_theta, xi_power=a.xi_power,
        theta0=_padded(law.state.theta_hat if asrc else a.theta_hat0, _N_THETA),
        gamma0=a.gamma0, K_bar=m.K_bar, K_max=m.K_max, epsilon=m.epsilon, K0=m.K0,
        kp=np.array(pd.kp, dtype=float), ki=np.array(pd.ki, dtype=float),
        kd=np.array(pd.kd, dtype=float), i_clamp=np.array(pd.i_clamp, dtype=float),
        pid_limit=pd.torque_limit, per_rad=p.counts_per_rev / (2.0 * math.pi),
        window=p.velocity_window, lim_nm=p.torque_limit_nm, slip_ratio=p.slip_ratio,
        slip_per_nm=p.slip_per_nm, slip_max=p.slip_max, a_r=p.disturbance_amplitude[0],
        a_l=p.disturbance_amplitude[1], om_r=f * p.disturbance_frequency[0],
        om_l=f * p.disturbance_frequency[1], cv=p.viscous_friction, fs=p.stribeck_friction,
        inv_vs=1.0 / p.stribeck_velocity, inv_ve=1.0 / p.friction_smoothing_velocity,
        r=p.wheel_radius, b=p.track_width, d=p.cm_offset, sw_t=sw_t, st_m11=m11,
        st_m12=m12, st_fc=fc, st_sat=sat, st_mass=mass, st_on=on, st_px=px,
        n_law=len(law.signal_names()), n_cols=len(cols), cols=cols, width=len(cols),
        hist_len=int(math.ceil(p.velocity_window / period)) + 4, t_seq=t_seq)
    return lane, (n, period, session.period_ns, n_sub, period / n_sub)


def _run(lanes: list[dict], shared: tuple, vector: bool) -> tuple[list, np.ndarray]:
    """Run ``lanes`` (sharing ``shared``) in one call; return their tables and statuses."""
    n, period, period_ns, n_sub, h = shared
    args = []
    for name, kind in _LANE:
        values = [lane[name] for lane in lanes]
        if kind == 's':                  # pad each schedule with its last entry
            size = max(len(v) for v in values)
            values = [np.concatenate([v, np.full(size - len(v), v[-1])]) for v in values]
        elif kind == 'c':                # pad each lane's columns (the lane reads its own)
            size = max(len(v) for v in values)
            values = [np.concatenate([v, np.zeros(size - len(v), dtype=np.int64)])
                      for v in values]
        arr = np.array(values, dtype=np.int64 if kind in 'ic' else float)
        args.append(np.ascontiguousarray(arr))
    width = max(lane['width'] for lane in lanes)
    tables = np.empty((len(lanes), n, width))
    status = np.empty(len(lanes), dtype=np.int64)
    LOOP(n, len(lanes), vector, period, period, period_ns, lanes[0]['t_seq'], n_sub, h,
         max(lane['hist_len'] for lane in lanes), *args, tables, status)
    return [tables[i, :, :lane['width']] for i, lane in enumerate(lanes)], status


def run_fast(session, plant, n: int) -> np.ndarray | None:
    """
    Return the table of ``n`` samples of the regular loop, or None where it does not apply.

    ``session`` and ``plant`` are fresh (as :func:`~asrc_ros.core.experiment.run` builds
    them); the table's columns are ``session.signal_names + plant.SIGNALS``.
    """
    if not eligible(session, plant):
        return None
    lane, shared = _lane(session, plant, n)
    (table,), status = _run([lane], shared, vector=False)
    return table if status[0] < 0 else None


def run_fast_many(runs, n: int, columns=None) -> list[np.ndarray | None]:
    """
    Return the tables of :func:`run_fast` for many ``(session, plant)`` runs of ``n`` samples.

    The runs that share their sample times and the plant's substeps run side by side,
    :data:`LANES` at a time, the plant's substeps vectorized over them; each table is the
    one :func:`run_fast` returns for that run alone (the same floats: a test compares), or
    None where the regular loop does not apply or ends. ``columns`` (one sequence of signal
    names per run) keeps only those columns of a run's table, in the record's order.
    """
    out: list[np.ndarray | None] = [None] * len(runs)
    groups: dict[tuple, list] = {}
    for i, (session, plant) in enumerate(runs):
        if eligible(session, plant):
            lane, shared = _lane(session, plant, n, None if columns is None else columns[i])
            groups.setdefault(shared, []).append((i, lane))
    for shared, members in groups.items():
        calls = -(-len(members) // LANES)          # as few calls as can hold them, as even
        for c in range(calls):
            part = members[c * len(members) // calls:(c + 1) * len(members) // calls]
            tables, status = _run([lane for _, lane in part], shared, vector=len(part) > 2)
            for (i, _), table, st in zip(part, tables, status):
                out[i] = table if st < 0 else None
    return out


def warm() -> bool:
    """Compile the kernels now (or load them from the cache); return whether they compiled."""
    from .experiment import run
    from .schema import defaults
    sim = defaults('asrc_simulator')
    for kind in _LAW_CODE:
        run({**defaults('asrc_controller'), 'controller': kind}, sim, 0.1)
    return LOOP.compiled


if __name__ == '__main__':       # scripts/venv.sh: compile once at set-up, not in a first run
    print(f'asrc_ros: compiled kernels {"ready" if warm() else "not available (no numba)"}')
