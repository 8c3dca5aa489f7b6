"""
The headless closed loop of the wheeled robot, compiled: what ``asrc_run`` and every sweep run.

The loop of :func:`asrc_ros.core.loop.experiment.run`, sample for sample, in one numba kernel: the
encoders (:func:`~asrc_ros.core.plants.encoders.encoder_read`), the session's regular sample
(:func:`~asrc_ros.core.loop.session._joint_jump`, ``_tracking_errors``, ``_clip_torque``), the law
(:func:`~asrc_ros.core.laws.asrc.asrc_update`, ``asmc_update``, ``pid_update``), the record
(``session._record_base``, ``_record_session``, ``plant._record_signals``) and the plant's step
(:func:`~asrc_ros.core.plants.pioneer3_model.hold`, ``held_period``). Every one of them is the
function the Python path calls, compiled (:mod:`asrc_ros.core.kernels.kernel`); this module only
schedules them and packs each run's parameters into arrays (``I_*``, ``L_*``, ``plant.P_*``). What
is not an equation is prepared in Python beforehand from the same objects: the session's sample
times, the reference at those times (the trajectory's own ``sample``), the payload schedule (the
plant's own ``_schedule``).

It covers the regular run only. Whenever the session would do anything else (re-anchor on a
joint jump, refuse a sample, a non-finite torque or plant state, encoder history beyond its
buffer), the kernel stops and :func:`run_fast` returns None: the caller runs the Python path,
which handles every case. A test compares both paths on both laws and several profiles.

The loop is lane-shaped: one call runs several runs side by side (:func:`run_fast_many`, what a
sweep's chunks use), each in its own lane with its own parameters, and ``asrc_run`` is one lane.
Side by side, the plant's substeps of :data:`LANES` lanes run at once in the fast forms of
:func:`~asrc_ros.core.plants.pioneer3_model.substep` (the friction's saturated branch as a select,
the heading's half-turn by its series), which the compiler vectorizes; a lane where those do not
hold in a period, or whose payload changes within it, steps that period through ``held_period`` as
it would alone. Every lane's record is the one it records alone, bit for bit (a test runs eleven
profiles both ways).
"""

from __future__ import annotations

import math

import numpy as np

from ..plants.encoders import encoder_read
from ..kernels.kernel import Kernel
from ..laws.base import LAWS, error_norms, filtered_error
from ..laws.asmc import AsmcLaw, asmc_update
from ..laws.asrc import AsrcLaw, asrc_update
from ..laws.pid import PidLaw, pid_update
from ..plants.odometry import SERIES_HALF, half_turn_series
from ..plants.pioneer3_model import (HELD, P_A_L, P_A_R, P_B, P_CV, P_D, P_FS, P_INV_VE, P_INV_VS,
                                     P_OM_L, P_OM_R, P_PER_RAD, P_R, P_WINDOW, S_END, S_FC, S_M11,
                                     S_M12, S_MASS, S_ON, S_PX, S_SAT, held_period,
                                     hold, record_signals,
                                     saturated_friction,
                                     substep)
from ..plants.pioneer3 import Pioneer3
from .session import (CONTROLLER_SIGNALS, SESSION_SIGNALS, _clip_torque, _joint_jump,
                      _record_base, _record_session, _tracking_errors)

__all__ = ['run_fast', 'run_fast_many', 'eligible', 'LOOP', 'LANES']

#: the laws this loop runs (each law's ``COMPILED`` branch of :func:`_loop`); the others take
#: the Python loop
_LAW_CODE = {kind: cls.COMPILED for kind, cls in LAWS.items() if cls.COMPILED is not None}


#: runs at once through the plant's vector path (a compile-time constant, so that LLVM can
#: prove the lanes' rows apart and vectorize the substeps over them; AVX2 takes 4 a step)
LANES = 8
#: the rows of the vector path's lane state: the substep's state (substep's st), its
#: per-lane parameters (prm without h), the period's slowest stage and largest half-turn
_ST, _PRM, _SLOW, _HALF, _ROWS = 0, 15, 35, 36, 37

#: the longest law state a lane holds (ASRC's theta_hat: 1, ||xi||, ||xi||^2)
_N_THETA = 3
#: the entries of a lane's integers (``ints[lane]``): its law's branch, how many signals the
#: law records, how many columns its table keeps, ASRC's n_theta and xi_power
(I_LAW, I_N_LAW, I_N_COLS, I_N_THETA, I_XI_POWER, N_INTS) = range(6)
#: the entries of a lane's controller parameters (``ctrl[lane]``): the session's (the joint
#: jump, the units per N m, the torque limit per joint in the law's units), then the laws'
#: (a matrix row by row, a vector entry by entry)
(L_JUMP, L_KAPPA, L_LIM, L_G, L_OMEGA, L_VARPI, L_ALPHA, L_ALPHA3, L_VARSIGMA, L_BETA,
 L_THETA_MAX, L_GAMMA_MAX, L_THETA0, L_GAMMA0, L_K_BAR, L_K_MAX, L_EPSILON, L_K0, L_KP, L_KI,
 L_KD, L_I_CLAMP, L_PID_LIMIT, L_INTEGRAL0, N_CTRL) = np.cumsum(
    (0, 1, 1, 2, 4, 4, 1, 3, 1, 1, 1, 3, 1, 3, 1, 1, 1, 1, 1, 2, 2, 2, 2, 1, 2)).tolist()
#: the entries of a lane's state at its start (``init[lane]``): the plant's true angles,
#: rates, pose (axle midpoint), time and last slip; its encoders' history (where it starts,
#: how many readings) and last rates; whether the session has stepped a sample (then its
#: angles and rates, which the first sample's joint jump is measured from) and its counters
#: (refused and skipped samples, re-anchors: a regular sample leaves them as they are)
(X_Q, X_W, X_POSE, X_T, X_SLIP, X_ENC, X_RATES, X_PREV, X_Q_PREV, X_QDOT_PREV, X_COUNTS,
 N_INIT) = np.cumsum((0, 2, 2, 3, 1, 2, 2, 2, 1, 2, 2, 3)).tolist()
#: the columns of a record before the law's (the controller's base signals, two joints), the
#: session's and the plant's
_C_LAW, _N_SESSION, _N_PLANT_SIGNALS = (len(CONTROLLER_SIGNALS), len(SESSION_SIGNALS),
                                        len(Pioneer3.SIGNALS))


def _pair(a, ln, i):
    """Return entries ``i, i + 1`` of lane ``ln``'s row of ``a`` (a view counts references)."""
    return a[ln, i], a[ln, i + 1]


def _triple(a, ln, i):
    """Return entries ``i .. i + 2`` of lane ``ln``'s row of ``a``."""
    return a[ln, i], a[ln, i + 1], a[ln, i + 2]


def _matrix2(a, ln, i):
    """Return the 2 x 2 matrix stored row by row from entry ``i`` of lane ``ln``'s row of ``a``."""
    return (a[ln, i], a[ln, i + 1]), (a[ln, i + 2], a[ln, i + 3])


def _loop(n, n_lanes, vector, T, gap, t_seq, n_sub, h, hist_t, hist_c, init, ints, ctrl, prm,
          sched, qd, qd_dot, cols, tables, status):
    """
    Run ``n`` samples of ``n_lanes`` runs side by side into ``tables``.

    Every array has one entry per lane: its encoders' readings so far (``hist_t``, ``hist_c``, as
    :func:`~asrc_ros.core.plants.encoders.encoder_read` keeps them, updated in place), its state
    at the start (``X_*``), its integers (``I_*``), its controller's parameters (``L_*``: the law's
    state among them), its plant's (``plant.P_*``), its payload schedule from now (``plant.S_*``),
    its reference at the sample times ``t_seq``, the columns its table keeps; ``tables[lane]`` is
    its record. The period ``T``, the stamp gap ``gap`` [ns] and the plant's ``n_sub`` substeps of
    ``h`` are the lanes' common ones. Each lane is the loop of one run, in the order it would run
    alone: its encoders, its session's regular sample, its law, its record, then the plant's step.
    ``vector`` runs the plant's substeps of up to :data:`LANES` lanes at once in the fast forms of
    :func:`~asrc_ros.core.plants.pioneer3_model.substep`; a lane where they do not hold in a period
    (a wheel rate near zero, a sharp turn) or whose payload changes within it steps that period by
    ``held_period``, as alone. Writes ``status[lane]``: -1, or the sample where that lane's regular
    path ends (it stops there).

    A sample's columns: the controller's base signals, the law's (``I_N_LAW``), the session's, the
    plant's, as :class:`~asrc_ros.core.loop.session.ControlSession` and
    :class:`~asrc_ros.core.plants.pioneer3.Pioneer3` name and write them; ``tables[lane]`` keeps
    the first ``I_N_COLS`` of them that ``cols[lane]`` lists (all, or what a sweep's metrics read:
    a third of the memory to write and read back).
    """
    L = n_lanes
    hist_len = hist_t.shape[1]
    start = np.zeros(L, dtype=np.int64)
    count = np.zeros(L, dtype=np.int64)
    rates = np.zeros((L, 2))
    q_meas = np.zeros((L, 2))
    q_prev = np.zeros((L, 2))
    qdot_prev = np.zeros((L, 2))
    q_true = np.zeros((L, 2))
    tau = np.zeros((L, 2))
    e_f = np.zeros((L, 2))
    theta = np.zeros((L, _N_THETA))
    integral = np.zeros((L, 2))
    gamma, K = np.zeros(L), np.zeros(L)
    wr, wl, x, y, phi, tp = (np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L),
                             np.zeros(L))
    slip_r, slip_l = np.zeros(L), np.zeros(L)
    c_phi, s_phi = np.ones(L), np.zeros(L)
    u_r, u_l, gr, gl = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    j = np.zeros(L, dtype=np.int64)          # each lane's payload state
    live = np.ones(L, dtype=np.bool_)
    prev = np.zeros(L, dtype=np.bool_)       # the session has a last sample
    # the helpers' outputs, one lane at a time: a lane's inputs go in as tuples of its values
    # and its outputs come out here, so that no sample makes a view of a lane's rows (numba
    # counts every view's references, atomically: that took 40 % of the loop's time)
    rates_1, q_1, tau_1, e_f_1 = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
    e_1, e_dot_1 = np.zeros(2), np.zeros(2)
    hist_t_1, hist_c_1 = np.zeros(hist_len), np.zeros(hist_len * 2, dtype=np.int64)
    theta_1, integral_1 = np.zeros(_N_THETA), np.zeros(2)
    # the substep's constant turns of the disturbance's phase, as _integrate computes them
    h2 = 0.5 * h
    ds_r, dc_r, ds_l, dc_l = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    for ln in range(L):
        ds_r[ln], dc_r[ln] = math.sin(prm[ln, P_OM_R] * h2), math.cos(prm[ln, P_OM_R] * h2)
        ds_l[ln], dc_l[ln] = math.sin(prm[ln, P_OM_L] * h2), math.cos(prm[ln, P_OM_L] * h2)
        for i in range(_N_THETA):
            theta[ln, i] = ctrl[ln, L_THETA0 + i]
        gamma[ln], K[ln] = ctrl[ln, L_GAMMA0], ctrl[ln, L_K0]
        integral[ln, 0], integral[ln, 1] = _pair(ctrl, ln, L_INTEGRAL0)
        q_true[ln, 0], q_true[ln, 1] = _pair(init, ln, X_Q)
        wr[ln], wl[ln] = _pair(init, ln, X_W)
        x[ln], y[ln], phi[ln] = _triple(init, ln, X_POSE)
        tp[ln] = init[ln, X_T]
        slip_r[ln], slip_l[ln] = _pair(init, ln, X_SLIP)
        start[ln], count[ln] = int(init[ln, X_ENC]), int(init[ln, X_ENC + 1])
        rates[ln, 0], rates[ln, 1] = _pair(init, ln, X_RATES)
        prev[ln] = init[ln, X_PREV] > 0.0
        q_prev[ln, 0], q_prev[ln, 1] = _pair(init, ln, X_Q_PREV)
        qdot_prev[ln, 0], qdot_prev[ln, 1] = _pair(init, ln, X_QDOT_PREV)
    lanes = np.zeros(_ROWS * LANES)
    row = np.zeros(_C_LAW + _N_SESSION + _N_PLANT_SIGNALS + ints[:, I_N_LAW].max())
    for ln in range(L):
        status[ln] = -1
    for k in range(n):
        for ln in range(L):
            if not live[ln]:
                continue
            c_sess = _C_LAW + ints[ln, I_N_LAW]
            c_plant = c_sess + _N_SESSION
            jj = j[ln]
            # -- the plant's encoders, then its signals (before the step)
            rates_1[0], rates_1[1] = rates[ln, 0], rates[ln, 1]
            for i in range(hist_len):
                hist_t_1[i] = hist_t[ln, i]
                hist_c_1[2 * i], hist_c_1[2 * i + 1] = hist_c[ln, 2 * i], hist_c[ln, 2 * i + 1]
            start[ln], count[ln], full = encoder_read(
                tp[ln], (q_true[ln, 0], q_true[ln, 1]), prm[ln, P_PER_RAD], prm[ln, P_WINDOW],
                hist_t_1, hist_c_1, start[ln], count[ln], rates_1, q_1)
            if full:
                status[ln], live[ln] = k, False
                continue
            for i in range(hist_len):
                hist_t[ln, i] = hist_t_1[i]
                hist_c[ln, 2 * i], hist_c[ln, 2 * i + 1] = hist_c_1[2 * i], hist_c_1[2 * i + 1]
            rates[ln, 0], rates[ln, 1] = rates_1[0], rates_1[1]
            q_meas[ln, 0], q_meas[ln, 1] = q_1[0], q_1[1]
            c_phi[ln], s_phi[ln] = math.cos(phi[ln]), math.sin(phi[ln])  # the period's too
            record_signals(row, c_plant, q_true[ln, 0], q_true[ln, 1], wr[ln], wl[ln], x[ln],
                           y[ln], phi[ln], prm[ln, P_D], c_phi[ln], s_phi[ln],
                           sched[ln, S_ON, jj], sched[ln, S_PX, jj], sched[ln, S_MASS, jj],
                           slip_r[ln], slip_l[ln])
            # -- the session's regular sample: a joint jump re-anchors (not here)
            q = (q_meas[ln, 0], q_meas[ln, 1])
            q_dot = (rates[ln, 0], rates[ln, 1])
            if (k > 0 or prev[ln]) and _joint_jump(
                    gap, q, q_dot, (q_prev[ln, 0], q_prev[ln, 1]),
                    (qdot_prev[ln, 0], qdot_prev[ln, 1])) > ctrl[ln, L_JUMP]:
                status[ln], live[ln] = k, False
                continue
            q_prev[ln, 0], q_prev[ln, 1] = q
            qdot_prev[ln, 0], qdot_prev[ln, 1] = q_dot
            qd_k = (qd[ln, k, 0], qd[ln, k, 1])
            qd_dot_k = (qd_dot[ln, k, 0], qd_dot[ln, k, 1])
            _tracking_errors(q, q_dot, qd_k, qd_dot_k, e_1, e_dot_1)
            e, e_dot = (e_1[0], e_1[1]), (e_dot_1[0], e_dot_1[1])
            Om = _matrix2(ctrl, ln, L_OMEGA)
            law = ints[ln, I_LAW]
            if law == 0:
                gamma_new, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, t_e, t_th, \
                    t_g, clipped = asrc_update(
                        e, e_dot, T, (theta[ln, 0], theta[ln, 1], theta[ln, 2]), gamma[ln],
                        _matrix2(ctrl, ln, L_G), Om, ctrl[ln, L_VARPI],
                        _triple(ctrl, ln, L_ALPHA), ctrl[ln, L_ALPHA3], ctrl[ln, L_VARSIGMA],
                        ctrl[ln, L_BETA], _triple(ctrl, ln, L_THETA_MAX), ctrl[ln, L_GAMMA_MAX],
                        ints[ln, I_N_THETA], ints[ln, I_XI_POWER], tau_1, e_f_1, theta_1)
            elif law == 1:
                K_new, norm_s, norm_e, norm_xi, branch, clipped = asmc_update(
                    e, e_dot, T, K[ln], Om, ctrl[ln, L_K_BAR], ctrl[ln, L_K_MAX],
                    ctrl[ln, L_EPSILON], ctrl[ln, L_BETA], tau_1, e_f_1)
            else:
                norm_e, norm_xi, clipped = pid_update(
                    e, e_dot, T, (integral[ln, 0], integral[ln, 1]), _pair(ctrl, ln, L_KP),
                    _pair(ctrl, ln, L_KI), _pair(ctrl, ln, L_KD), _pair(ctrl, ln, L_I_CLAMP),
                    ctrl[ln, L_PID_LIMIT], tau_1, integral_1, e_f_1)
                branch = 3
            if not (math.isfinite(tau_1[0]) and math.isfinite(tau_1[1])):
                status[ln], live[ln] = k, False
                continue
            saturated = _clip_torque(tau_1, _pair(ctrl, ln, L_LIM))
            tau[ln, 0], tau[ln, 1] = tau_1[0], tau_1[1]
            e_f[ln, 0], e_f[ln, 1] = e_f_1[0], e_f_1[1]
            # -- the record, in the session's order
            _record_base(row, t_seq[k], qd_k, qd_dot_k, q, q_dot, e, e_dot,
                         (e_f_1[0], e_f_1[1]), norm_e, math.hypot(e_f_1[0], e_f_1[1]),
                         norm_xi, (tau_1[0], tau_1[1]), math.hypot(tau_1[0], tau_1[1]))
            if law == 0:
                nt = ints[ln, I_N_THETA]
                for i in range(nt):
                    row[_C_LAW + i] = theta[ln, i]
                    theta[ln, i] = theta_1[i]
                row[_C_LAW + nt] = gamma[ln]
                row[_C_LAW + nt + 1] = rho_hat
                row[_C_LAW + nt + 2] = branch
                row[_C_LAW + nt + 3] = t_e
                row[_C_LAW + nt + 4] = t_th
                row[_C_LAW + nt + 5] = t_g
                row[_C_LAW + nt + 6] = clipped
                gamma[ln] = gamma_new
            elif law == 1:
                row[_C_LAW] = K[ln]
                row[_C_LAW + 1] = branch
                row[_C_LAW + 2] = clipped
                K[ln] = K_new
            else:
                for i in range(2):
                    integral[ln, i] = integral_1[i]
                    row[_C_LAW + i] = integral[ln, i]
                row[_C_LAW + 2] = branch
                row[_C_LAW + 3] = clipped
            # enabled, the counters as they were, not stale
            _record_session(row, c_sess, 1.0, init[ln, X_COUNTS], 0.0, saturated,
                            init[ln, X_COUNTS + 1], init[ln, X_COUNTS + 2])
            for i in range(ints[ln, I_N_COLS]):      # the columns the lane's table keeps
                tables[ln, k, i] = row[cols[ln, i]]
            # -- the plant's step (Pioneer3.step): the command held for one period, in N m
            u_r[ln], u_l[ln], _, slip_r[ln], slip_l[ln] = hold(
                tau_1[0] / ctrl[ln, L_KAPPA], tau_1[1] / ctrl[ln, L_KAPPA], prm, ln)
            gr[ln], gl[ln] = 1.0 - slip_r[ln], 1.0 - slip_l[ln]
        if vector:
            # the lanes' state and parameters into the flat lanes (row v of lane ln at
            # v * LANES + ln), each as _integrate starts a period: the disturbance's phase and
            # the heading from the C library, u - d_s at the period's start; lanes beyond L or
            # no longer live run on zeros, and nobody takes them
            for ln in range(LANES):
                if ln < L and live[ln]:
                    t0 = tp[ln]
                    jj = j[ln]
                    lanes[(_ST + 0) * LANES + ln] = wr[ln]
                    lanes[(_ST + 1) * LANES + ln] = wl[ln]
                    lanes[(_ST + 2) * LANES + ln] = q_true[ln, 0]
                    lanes[(_ST + 3) * LANES + ln] = q_true[ln, 1]
                    lanes[(_ST + 4) * LANES + ln] = x[ln]
                    lanes[(_ST + 5) * LANES + ln] = y[ln]
                    lanes[(_ST + 6) * LANES + ln] = phi[ln]
                    a_r, a_l = prm[ln, P_A_R], prm[ln, P_A_L]
                    s_r, c_r = math.sin(prm[ln, P_OM_R] * t0), math.cos(prm[ln, P_OM_R] * t0)
                    s_l, c_l = math.sin(prm[ln, P_OM_L] * t0), math.cos(prm[ln, P_OM_L] * t0)
                    lanes[(_ST + 7) * LANES + ln] = u_r[ln] - a_r * s_r
                    lanes[(_ST + 8) * LANES + ln] = u_l[ln] - a_l * c_l
                    lanes[(_ST + 9) * LANES + ln], lanes[(_ST + 10) * LANES + ln] = s_r, c_r
                    lanes[(_ST + 11) * LANES + ln], lanes[(_ST + 12) * LANES + ln] = s_l, c_l
                    lanes[(_ST + 13) * LANES + ln] = c_phi[ln]      # cos, sin of phi: its
                    lanes[(_ST + 14) * LANES + ln] = s_phi[ln]      # record's this sample
                    v_prm = (u_r[ln], u_l[ln], a_r, a_l, ds_r[ln], dc_r[ln], ds_l[ln],
                             dc_l[ln], sched[ln, S_M11, jj], sched[ln, S_M12, jj],
                             prm[ln, P_CV], sched[ln, S_FC, jj], prm[ln, P_FS],
                             prm[ln, P_INV_VS], prm[ln, P_INV_VE], sched[ln, S_SAT, jj], gr[ln],
                             gl[ln], prm[ln, P_R], prm[ln, P_R] / prm[ln, P_B])
                    for v in range(20):
                        lanes[(_PRM + v) * LANES + ln] = v_prm[v]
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
            if vector and ln < LANES and rows[_SLOW, ln] > sched[ln, S_SAT, jj] \
                    and rows[_HALF, ln] < SERIES_HALF \
                    and t0 + (n_sub - 1) * h < sched[ln, S_END, jj] - 1e-9:
                wr[ln], wl[ln] = rows[_ST + 0, ln], rows[_ST + 1, ln]
                qr, ql = rows[_ST + 2, ln], rows[_ST + 3, ln]
                x[ln], y[ln], phi[ln] = rows[_ST + 4, ln], rows[_ST + 5, ln], \
                    rows[_ST + 6, ln]
                while t0 + T >= sched[ln, S_END, jj] - 1e-9:    # a change due at its end
                    jj += 1
            else:
                wr[ln], wl[ln], qr, ql, x[ln], y[ln], phi[ln], jj = held_period(
                    t0, T, n_sub, h, wr[ln], wl[ln], q_true[ln, 0], q_true[ln, 1], x[ln],
                    y[ln], phi[ln], u_r[ln], u_l[ln], gr[ln], gl[ln], prm, sched, ln, jj,
                    False)
            tp[ln] = t0 + T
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

    The lanes as :func:`_loop` loaded them (flat: row ``v`` of lane ``ln`` at ``v * LANES + ln``,
    offsets the compiler knows, so that it vectorizes over the lanes) run
    :func:`~asrc_ros.core.plants.pioneer3_model.substep` in its fast forms; the caller takes a
    lane's result only where those held throughout (``lanes[_SLOW]`` above the saturation speed,
    ``lanes[_HALF]`` below ``SERIES_HALF``). Compiled on its own, with one array in (each array a
    call passes counts a reference).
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
            st, slowest, half = substep(st, prm, saturated_friction, half_turn_series)
            (lanes[0 * LANES + ln], lanes[1 * LANES + ln], lanes[2 * LANES + ln],
             lanes[3 * LANES + ln], lanes[4 * LANES + ln], lanes[5 * LANES + ln],
             lanes[6 * LANES + ln], lanes[7 * LANES + ln], lanes[8 * LANES + ln],
             lanes[9 * LANES + ln], lanes[10 * LANES + ln], lanes[11 * LANES + ln],
             lanes[12 * LANES + ln], lanes[13 * LANES + ln], lanes[14 * LANES + ln]) = st
            lanes[_SLOW * LANES + ln] = min(lanes[_SLOW * LANES + ln], slowest)
            lanes[_HALF * LANES + ln] = max(lanes[_HALF * LANES + ln], half)


#: the compiled loop (plain Python without numba: correct, slow; the caller does not use it)
LOOP = Kernel(_loop, helpers=(*HELD.helpers, held_period, hold, record_signals,
                              encoder_read, filtered_error, error_norms, asrc_update,
                              asmc_update, pid_update, _joint_jump, _tracking_errors,
                              _clip_torque, _record_base, _record_session, _pair, _triple,
                              _matrix2, _vector_period),
              outline=(*HELD.outline, _vector_period))     # 31 arguments; vectorized


def eligible(session, plant) -> bool:
    """
    Whether :func:`run_fast` can run this loop: the robot, the regular path, numba.

    A fresh session starts on a plant at rest at 0 with a relative trajectory; a running one
    (a prediction's copy) goes on from its last sample on the plant's state, a change of
    trajectory pending (a re-anchor) excepted.
    """
    from ..reference.references import Reference
    ref = session.controller.reference
    pending = session._pending
    fresh = session._used is None
    return (LOOP.compiled and type(plant) is Pioneer3
            and not plant.params.velocity_coupling
            and session.law.kind in _LAW_CODE
            and session.config.session.joints == session.config.session.law_joints
            == tuple(plant.joints)
            and isinstance(ref, Reference) and session.enabled and not session._reanchor
            and (pending is None or pending.trajectory == session.config.trajectory)
            and session.period_ns <= session._gap_ns
            and (not fresh or (ref.relative and not hasattr(ref.trajectory, 'start_at')
                               and plant.t == 0.0 and plant.q == [0.0, 0.0]
                               and plant.w == [0.0, 0.0]))
            and plant.encoders._count <= _hist_len(plant, session.period) // 2)


def _hist_len(plant, period: float) -> int:
    """Return the encoder readings a lane keeps: a velocity window's, and some."""
    return int(math.ceil(plant.params.velocity_window / period)) + 4


def _reference(reference, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the reference at every ``t``, as the session samples it one ``t`` after another.

    A trajectory as it is or shifted, by arrays when its ``sample`` takes them; one blending
    out a re-anchor's rate (its state changes as it is sampled) on a copy, time by time.
    """
    import copy
    if reference.dv or reference.dq:
        ref = copy.deepcopy(reference)
        rows = [ref.sample(float(x)) for x in t]
        return (np.array([r[0] for r in rows], dtype=float),
                np.array([r[1] for r in rows], dtype=float))
    trajectory = reference.trajectory
    try:
        qd, qd_dot, _ = trajectory.sample(t)
        qd = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), t.shape)
                              for v in qd])
        qd_dot = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), t.shape)
                                  for v in qd_dot])
        if qd.shape != (len(t), 2) or qd_dot.shape != (len(t), 2):
            raise ValueError('not one row per time')
    except (TypeError, ValueError):
        rows = [trajectory.sample(float(x)) for x in t]
        qd = np.array([r[0] for r in rows], dtype=float)
        qd_dot = np.array([r[1] for r in rows], dtype=float)
    if reference.shift:                         # q^d + shift, entry by entry as the session
        qd = qd + np.asarray(reference.shift, dtype=float)
    return qd, qd_dot


def _init(session, plant, hist_len: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a lane's state at its start (``X_*``) and its encoders' readings so far."""
    init = np.zeros(N_INIT)
    init[X_Q:X_Q + 2], init[X_W:X_W + 2] = plant.q, plant.w
    init[X_POSE:X_POSE + 3] = plant.x, plant.y, plant.phi
    init[X_T] = plant.t
    init[X_SLIP:X_SLIP + 2] = plant.slip
    enc = plant.encoders
    count = enc._count
    init[X_ENC:X_ENC + 2] = 0, count
    init[X_RATES:X_RATES + 2] = enc._rates
    hist_t = np.zeros(hist_len)
    hist_c = np.zeros(2 * hist_len, dtype=np.int64)
    hist_t[:count] = enc._hist_t[enc._start:enc._start + count]
    hist_c[:2 * count] = enc._hist_c[2 * enc._start:2 * (enc._start + count)]
    init[X_COUNTS:X_COUNTS + 3] = session.rejected, session.skipped, session.reanchors
    used = session._used
    if used is not None:
        init[X_PREV] = 1.0
        init[X_Q_PREV:X_Q_PREV + 2], init[X_QDOT_PREV:X_QDOT_PREV + 2] = used.q, used.q_dot
    return init, hist_t, hist_c


def _lane(session, plant, n: int, columns=None) -> tuple[dict, tuple]:
    """
    Return one run's inputs to :func:`_loop` (a lane) and what the lanes of a call share.

    ``session`` and ``plant`` are as :func:`eligible` takes them (a change pending on the
    session is applied now, as its next sample would); the lane's table has the columns
    ``session.signal_names + plant.SIGNALS``, or of those the ones named in ``columns``, in
    that order.
    """
    session.apply_pending()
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
    used = session._used
    if used is None:
        np.add.accumulate(np.full(n - 1, session.period_ns / 1e9), out=t_seq[1:])
    else:
        steps = np.full(n + 1, session.period_ns / 1e9)
        steps[0] = used.t
        t_seq[:] = np.add.accumulate(steps)[1:]
    qd, qd_dot = _reference(session.controller.reference, t_seq)
    n_sub = max(1, math.ceil(period / (1.0 / p.integration_rate_hz) - 1e-9))
    law = session.law
    st = law.state
    asrc, asmc, pid = (law.kind == kind for kind in (AsrcLaw.kind, AsmcLaw.kind, PidLaw.kind))
    ints = np.zeros(N_INTS, dtype=np.int64)
    ints[[I_LAW, I_N_LAW, I_N_COLS, I_N_THETA, I_XI_POWER]] = (
        _LAW_CODE[law.kind], len(law.signal_names()), len(cols), a.n_theta, a.xi_power)
    ctrl = np.zeros(N_CTRL)
    for at, value in ((L_JUMP, cfg.session.max_joint_jump),
                      (L_KAPPA, session.controller.units_per_nm),
                      (L_LIM, session.controller.limits), (L_G, a.G),
                      (L_OMEGA, a.Omega if asrc else m.Omega), (L_VARPI, a.varpi),
                      (L_ALPHA, a.alpha), (L_ALPHA3, a.alpha3), (L_VARSIGMA, a.varsigma),
                      (L_BETA, a.beta if asrc else m.beta), (L_THETA_MAX, a.theta_hat_max),
                      (L_GAMMA_MAX, a.gamma_max),
                      (L_THETA0, st.theta_hat if asrc else a.theta_hat0),
                      (L_GAMMA0, st.gamma if asrc else a.gamma0), (L_K_BAR, m.K_bar),
                      (L_K_MAX, m.K_max), (L_EPSILON, m.epsilon),
                      (L_K0, st.K if asmc else m.K0), (L_KP, pd.kp), (L_KI, pd.ki),
                      (L_KD, pd.kd), (L_I_CLAMP, pd.i_clamp), (L_PID_LIMIT, pd.torque_limit),
                      (L_INTEGRAL0, st.integral if pid else (0.0, 0.0))):
        flat = np.ravel(np.asarray(value, dtype=float))
        ctrl[at:at + len(flat)] = flat
    # the plant's payload schedule over the run: its own switches from now
    sched = plant.schedule_ahead(plant.t + n * period + 1.0)[0]
    hist_len = _hist_len(plant, period)
    init, hist_t, hist_c = _init(session, plant, hist_len)
    lane = dict(ints=ints, ctrl=ctrl, prm=plant.packed()[0], sched=sched, qd=qd,
                qd_dot=qd_dot, cols=cols, t_seq=t_seq, init=init, hist_t=hist_t,
                hist_c=hist_c)
    # the lanes of a call share their sample times, substeps and encoder buffer
    return lane, (n, period, session.period_ns, n_sub, period / n_sub, hist_len,
                  float(t_seq[0]))


def _stack(values, pad) -> np.ndarray:
    """Return the lanes' arrays as one, each padded along its last axis by ``pad`` of it."""
    size = max(v.shape[-1] for v in values)
    return np.ascontiguousarray(np.stack([np.concatenate(
        [v, np.repeat(pad(v), size - v.shape[-1], axis=-1)], axis=-1) for v in values]))


def _run(lanes: list[dict], shared: tuple, vector: bool) -> tuple[list, np.ndarray]:
    """Run ``lanes`` (sharing ``shared``) in one call; return their tables and statuses."""
    n, period, period_ns, n_sub, h = shared[:5]
    ints, ctrl, prm, qd, qd_dot, init, hist_t, hist_c = (
        np.stack([lane[name] for lane in lanes])
        for name in ('ints', 'ctrl', 'prm', 'qd', 'qd_dot', 'init', 'hist_t', 'hist_c'))
    # a schedule padded with its last state (lasting for ever); the columns with zeros, each
    # lane reading only its own
    sched = _stack([lane['sched'] for lane in lanes], lambda v: v[..., -1:])
    cols = _stack([lane['cols'] for lane in lanes], lambda v: np.zeros(1, dtype=np.int64))
    width = max(len(lane['cols']) for lane in lanes)
    tables = np.empty((len(lanes), n, width))
    status = np.empty(len(lanes), dtype=np.int64)
    LOOP(n, len(lanes), vector, period, period_ns, lanes[0]['t_seq'], n_sub, h, hist_t, hist_c,
         init, ints, ctrl, prm, sched, qd, qd_dot, cols, tables, status)
    return [tables[i, :, :len(lane['cols'])] for i, lane in enumerate(lanes)], status


def run_fast(session, plant, n: int) -> np.ndarray | None:
    """
    Return the table of ``n`` samples of the regular loop, or None where it does not apply.

    ``session`` and ``plant`` are fresh (as :func:`~asrc_ros.core.loop.experiment.run` builds
    them) or a running loop's (a prediction's copies, see :func:`eligible`); the table's
    columns are ``session.signal_names + plant.SIGNALS``. The session's state does not
    advance (its pending change is applied).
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
    from ..plants.base import make_plant
    from .session import ControlSession
    from .simulator import SimulatorConfig
    sim = SimulatorConfig.from_values({})
    for kind in _LAW_CODE:
        session = ControlSession({'controller': kind})
        run_fast(session, make_plant(sim.plant), 5)
    return LOOP.compiled and HELD.compiled
