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
"""

from __future__ import annotations

import math

import numpy as np

from .encoders import _encoder_read
from .kernels import Kernel
from .laws import _asmc_update, _asrc_update, _error_norms, _filtered_error, _pid_update
from .plant import (Pioneer3, _accel, _friction, _half_turn, _half_turn_series, _integrate,
                    _saturated_friction, _substep, _wheel_friction)

__all__ = ['run_fast', 'eligible', 'LOOP']

_LAW_CODE = {'asrc': 0, 'asmc': 1, 'pid': 2}


def _loop(n, law, T, period_s, gap, jump, t_seq, qd, qd_dot, kappa, lim_cmd,
          # the law's constants (those of the other laws unused)
          G, Omega, varpi, alpha, alpha3, varsigma, beta, theta_max, gamma_max, n_theta,
          xi_power, theta0, gamma0, K_bar, K_max, epsilon, K0, kp, ki, kd, i_clamp,
          pid_limit,
          # the plant
          per_rad, window, hist_len, n_sub, h, lim_nm, slip_ratio, slip_per_nm, slip_max,
          a_r, a_l, om_r, om_l, cv, fs, inv_vs, inv_ve, r, b, d, sw_t, st_m11, st_m12, st_fc,
          st_sat, st_mass, st_on, st_px, n_law, table):
    """
    Run ``n`` samples into ``table``; return -1, or the sample where the regular path ends.

    The columns: the controller's base signals (21), the law's (``n_law``), the session's (6),
    the plant's (12), as :class:`~asrc_ros.core.session.ControlSession` and
    :class:`~asrc_ros.core.plant.Pioneer3` name them.
    """
    hist_t = np.zeros(hist_len)
    hist_c = np.zeros((hist_len, 2), dtype=np.int64)
    start, count = 0, 0
    rates = np.zeros(2)
    q_meas = np.zeros(2)
    q_prev = np.zeros(2)
    qdot_prev = np.zeros(2)
    q_true = np.zeros(2)
    e = np.zeros(2)
    e_dot = np.zeros(2)
    tau = np.zeros(2)
    e_f = np.zeros(2)
    theta = theta0.copy()
    theta_new = np.zeros(n_theta)
    integral = np.zeros(2)
    integral_new = np.zeros(2)
    gamma, K = gamma0, K0
    wr, wl, x, y, phi, tp = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    slip_r, slip_l = 0.0, 0.0
    j = 0                                     # the payload state
    c_law = 21
    c_sess = c_law + n_law
    c_plant = c_sess + 6
    for k in range(n):
        # -- the plant's encoders, then its signals (before the step)
        start, count, full = _encoder_read(tp, q_true, per_rad, window, hist_t, hist_c, start,
                                           count, rates, q_meas)
        if full:
            return k
        row = table[k]
        row[c_plant + 0] = q_true[0]
        row[c_plant + 1] = q_true[1]
        row[c_plant + 2] = wr
        row[c_plant + 3] = wl
        row[c_plant + 4] = x + d * math.cos(phi)
        row[c_plant + 5] = y + d * math.sin(phi)
        row[c_plant + 6] = phi
        row[c_plant + 7] = st_on[j]
        row[c_plant + 8] = st_px[j]
        row[c_plant + 9] = st_mass[j]
        row[c_plant + 10] = slip_r
        row[c_plant + 11] = slip_l
        # -- the session's regular path: a joint jump re-anchors (not here)
        if k > 0:
            hh = 0.5e-9 * gap
            moved = 0.0
            for i in range(2):
                m = abs(q_meas[i] - q_prev[i] - hh * (rates[i] + qdot_prev[i]))
                if m > moved:
                    moved = m
            if moved > jump:
                return k
        for i in range(2):
            q_prev[i] = q_meas[i]
            qdot_prev[i] = rates[i]
            e[i] = q_meas[i] - qd[k, i]
            e_dot[i] = rates[i] - qd_dot[k, i]
        if law == 0:
            gamma_new, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, t_e, t_th, t_g, \
                clipped = _asrc_update(e, e_dot, T, theta, gamma, G, Omega, varpi, alpha,
                                       alpha3, varsigma, beta, theta_max, gamma_max, n_theta,
                                       xi_power, tau, e_f, theta_new)
        elif law == 1:
            K_new, norm_s, norm_e, norm_xi, branch, clipped = _asmc_update(
                e, e_dot, T, K, Omega, K_bar, K_max, epsilon, beta, tau, e_f)
        else:
            norm_e, norm_xi, clipped = _pid_update(e, e_dot, T, integral, kp, ki, kd, i_clamp,
                                                   pid_limit, tau, integral_new, e_f)
            branch = 3
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            return k
        saturated = False
        for i in range(2):
            if abs(tau[i]) > lim_cmd[i]:
                saturated = True
        if saturated:
            for i in range(2):
                tau[i] = min(max(tau[i], -lim_cmd[i]), lim_cmd[i])
        # -- the record, in the session's order
        row[0] = t_seq[k]
        for i in range(2):
            row[1 + i] = qd[k, i]
            row[3 + i] = qd_dot[k, i]
            row[5 + i] = q_meas[i]
            row[7 + i] = rates[i]
            row[9 + i] = e[i]
            row[11 + i] = e_dot[i]
            row[13 + i] = e_f[i]
            row[18 + i] = tau[i]
        row[15] = norm_e
        row[16] = math.hypot(e_f[0], e_f[1])
        row[17] = norm_xi
        row[20] = math.hypot(tau[0], tau[1])
        if law == 0:
            for i in range(n_theta):
                row[c_law + i] = theta[i]
                theta[i] = theta_new[i]
            row[c_law + n_theta] = gamma
            row[c_law + n_theta + 1] = rho_hat
            row[c_law + n_theta + 2] = branch
            row[c_law + n_theta + 3] = t_e
            row[c_law + n_theta + 4] = t_th
            row[c_law + n_theta + 5] = t_g
            row[c_law + n_theta + 6] = clipped
            gamma = gamma_new
        elif law == 1:
            row[c_law] = K
            row[c_law + 1] = branch
            row[c_law + 2] = clipped
            K = K_new
        else:
            for i in range(2):
                integral[i] = integral_new[i]
                row[c_law + i] = integral[i]
            row[c_law + 2] = branch
            row[c_law + 3] = clipped
        row[c_sess] = 1.0                       # enabled
        row[c_sess + 1] = 0.0                   # rejected samples
        row[c_sess + 2] = 0.0                   # stale
        row[c_sess + 3] = saturated
        row[c_sess + 4] = 0.0                   # skipped samples
        row[c_sess + 5] = 0.0                   # re-anchors
        # -- the plant's step (Pioneer3.step), the command held for one period
        u_r, u_l = tau[0] / kappa, tau[1] / kappa           # N m on the wire
        if abs(u_r) > lim_nm or abs(u_l) > lim_nm:           # the motors saturate
            u_r, u_l = min(max(u_r, -lim_nm), lim_nm), min(max(u_l, -lim_nm), lim_nm)
        slip_r = min(slip_ratio + slip_per_nm * abs(u_r), slip_max)
        slip_l = min(slip_ratio + slip_per_nm * abs(u_l), slip_max)
        gr, gl = 1.0 - slip_r, 1.0 - slip_l
        t0 = tp
        pr1, pl1 = u_r - a_r * math.sin(om_r * t0), u_l - a_l * math.cos(om_l * t0)
        qr, ql = q_true[0], q_true[1]
        i = 0
        while i < n_sub:
            kk = n_sub
            if t0 + (n_sub - 1) * h >= sw_t[j] - 1e-9:
                kk = i
                while t0 + kk * h < sw_t[j] - 1e-9:
                    kk += 1
            if kk > i:
                wr, wl, qr, ql, x, y, phi, pr1, pl1 = _integrate(
                    i, kk, t0, h, wr, wl, qr, ql, x, y, phi, pr1, pl1, u_r, u_l, a_r, a_l,
                    om_r, om_l, st_m11[j], st_m12[j], cv, st_fc[j], fs, inv_vs, inv_ve,
                    st_sat[j], gr, gl, r, b)
            if kk < n_sub:
                while t0 + kk * h >= sw_t[j] - 1e-9:
                    j += 1
            i = kk
        tp = t0 + period_s
        while tp >= sw_t[j] - 1e-9:
            j += 1
        if not (math.isfinite(qr) and math.isfinite(ql) and math.isfinite(wr) and
                math.isfinite(wl) and math.isfinite(x) and math.isfinite(y) and
                math.isfinite(phi)):
            return k
        q_true[0], q_true[1] = qr, ql
    return -1


#: the compiled loop (plain Python without numba: correct, slow; the caller does not use it)
LOOP = Kernel(_loop, helpers=(_friction, _saturated_friction, _wheel_friction, _accel,
                              _half_turn_series, _half_turn, _substep, _integrate, _encoder_read,
                              _filtered_error, _error_norms, _asrc_update, _asmc_update,
                              _pid_update),
              outline=(_integrate,))        # 31 arguments: numba cannot inline the call


def eligible(session, plant) -> bool:
    """Whether :func:`run_fast` can run this loop: the robot, a relative trajectory, numba."""
    from .references import Reference
    ref = session.controller.reference
    return (LOOP.compiled and isinstance(plant, Pioneer3) and plant.t == 0.0
            and session.law.kind in _LAW_CODE and len(session.config.session.joints) == 2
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


def run_fast(session, plant, n: int) -> np.ndarray | None:
    """
    Return the table of ``n`` samples of the regular loop, or None where it does not apply.

    ``session`` and ``plant`` are fresh (as :func:`~asrc_ros.core.experiment.run` builds
    them); the table's columns are ``session.signal_names + plant.SIGNALS``.
    """
    if not eligible(session, plant):
        return None
    cfg = session.config
    laws = cfg.laws
    a, m, pd = laws['asrc'], laws['asmc'], laws['pid']
    p = plant.params
    period = session.period
    # the session's sample times: each the last plus the stamp gap, as on_sample adds them
    # (np.add.accumulate adds in order, so the same floats as that loop)
    t_seq = np.zeros(n)
    np.add.accumulate(np.full(n - 1, session.period_ns / 1e9), out=t_seq[1:])
    qd, qd_dot = _reference(session.controller.reference.trajectory, t_seq)
    sw_t, (m11, m12, fc, sat, mass, on, px) = _payload_schedule(p, n * period)
    n_sub = max(1, math.ceil(period / (1.0 / p.integration_rate_hz) - 1e-9))
    n_law = len(session.law.signal_names())
    table = np.empty((n, len(session.signal_names) + len(plant.SIGNALS)))
    kappa = session.controller.units_per_nm
    f = 2.0 * math.pi
    hist_len = int(math.ceil(p.velocity_window / period)) + 4
    law = session.law
    theta0 = np.array(law.state.theta_hat if law.kind == 'asrc' else a.theta_hat0, dtype=float)
    status = LOOP(
        n, _LAW_CODE[law.kind], period, period, session.period_ns,
        cfg.session.max_joint_jump, t_seq, np.ascontiguousarray(qd),
        np.ascontiguousarray(qd_dot), kappa,
        np.array(session.controller.limits, dtype=float),
        _matrix(a.G), _matrix(a.Omega if law.kind == 'asrc' else m.Omega), a.varpi,
        np.array(a.alpha, dtype=float), a.alpha3, a.varsigma,
        a.beta if law.kind == 'asrc' else m.beta, np.array(a.theta_hat_max, dtype=float),
        a.gamma_max, a.n_theta, a.xi_power, theta0, a.gamma0, m.K_bar, m.K_max, m.epsilon,
        m.K0, np.array(pd.kp, dtype=float), np.array(pd.ki, dtype=float),
        np.array(pd.kd, dtype=float), np.array(pd.i_clamp, dtype=float), pd.torque_limit,
        p.counts_per_rev / (2.0 * math.pi), p.velocity_window, hist_len, n_sub,
        period / n_sub, p.torque_limit_nm, p.slip_ratio, p.slip_per_nm, p.slip_max,
        p.disturbance_amplitude[0], p.disturbance_amplitude[1],
        f * p.disturbance_frequency[0], f * p.disturbance_frequency[1],
        p.viscous_friction, p.stribeck_friction, 1.0 / p.stribeck_velocity,
        1.0 / p.friction_smoothing_velocity, p.wheel_radius, p.track_width, p.cm_offset,
        sw_t, m11, m12, fc, sat, mass, on, px, n_law, table)
    return table if status < 0 else None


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
