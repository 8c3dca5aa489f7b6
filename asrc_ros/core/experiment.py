"""
A headless closed-loop run: controller and simulated Pioneer 3 in one process, no ROS.

The schedule is the real loop's: at each sample ``t_k = k T`` the encoders are read, the
trajectory sampled, the law computes ``tau``, and the plant integrates with ``tau`` held for
``T`` (zero-order hold). The ROS nodes run this same schedule over DDS in lockstep.

Usage::

    params = load_params(['config/pioneer3.yaml', 'config/asrc1.yaml'])
    result = run(params['asrc_controller'], params['asrc_simulator'], duration=60.0)
    result.metrics['rms_ep_m']
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import odometry
from .errors import ParameterError
from .laws import AsmcLaw, AsrcLaw, Law, PidLaw, make_law
from .plant import Pioneer3, PlantParams
from .trajectories import Trajectory, make_trajectory

__all__ = ['Controller', 'ExperimentResult', 'run', 'metrics_of']


class Controller:
    """
    The law, the trajectory and the torque limit of one controller, as the node holds them.

    ``compute(t, q, q_dot, dt)`` is one sample: errors from the measured wheel state and the
    desired trajectory at ``t``, then the (limited) torque.
    """

    def __init__(self, values: dict[str, Any], *, wheel_radius: float = 0.097,
                 track_width: float = 0.381) -> None:
        kind = values.get('controller', 'asrc')
        law_values = dict(values)
        limit = float(values.get('torque_limit', 0.0))
        if not (limit >= 0.0 and math.isfinite(limit)):
            raise ParameterError('torque_limit', limit, 'must be a finite number >= 0')
        rate = float(values.get('rate_hz', 50.0))
        if not (rate > 0.0 and math.isfinite(rate)):
            raise ParameterError('rate_hz', rate, 'must be a finite number > 0')
        self.period = 1.0 / rate
        self.torque_limit = limit
        self.law: Law = make_law(kind, law_values)
        self.trajectory: Trajectory = make_trajectory(values, wheel_radius=wheel_radius,
                                                      track_width=track_width)
        self.e = [0.0, 0.0]
        self.e_dot = [0.0, 0.0]
        self.desired = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))

    def compute(self, t: float, q, q_dot, dt: float) -> list[float]:
        """One sample at time ``t`` from measured wheel angles ``q`` and rates ``q_dot``."""
        self.desired = qd, qd_dot, _ = self.trajectory.sample(t)
        self.e = [q[0] - qd[0], q[1] - qd[1]]
        self.e_dot = [q_dot[0] - qd_dot[0], q_dot[1] - qd_dot[1]]
        tau = self.law.step(self.e, self.e_dot, dt)
        lim = self.torque_limit
        if lim > 0.0:
            tau = [min(max(x, -lim), lim) for x in tau]
        return tau


@dataclass
class ExperimentResult:
    """Time series of every signal of the loop (one row per sample) and the run's metrics."""

    signals: dict[str, np.ndarray]
    metrics: dict[str, float]

    def save(self, out: str | Path) -> list[Path]:
        """Write ``timeseries.csv`` (one column per signal) and ``metrics.json`` into ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        names = list(self.signals)
        table = np.column_stack([self.signals[n] for n in names])
        ts = out / 'timeseries.csv'
        with ts.open('w', newline='') as fh:
            writer = csv.writer(fh)
            writer.writerow(names)
            writer.writerows(table.tolist())
        mj = out / 'metrics.json'
        mj.write_text(json.dumps(self.metrics, indent=2, sort_keys=True) + '\n')
        return [ts, mj]


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float('nan')


def metrics_of(signals: dict[str, np.ndarray], plant: PlantParams) -> dict[str, float]:
    """
    The paper's metrics from a run's signals, as Section III defines them.

    ``E_p``: distance of the desired and actual ``(x_c, y_c)``, both through eq. (S) from the
    start pose where the wheels read 0: the desired pose from ``q^d`` (its rates, after the
    initial offset ``q^d(t0)`` has moved the desired robot ahead), the actual from the
    encoder-measured wheel motion, as the paper; ``E_p_truth`` against the ground-truth pose.

    ``E_p_rates`` is the other reading of the paper: both poses integrated from the same start
    pose by the rates alone, so the initial offset is never recovered; its floor is the
    distance the offset rolls (``r_w pi/10 = 3.05 cm`` for the paper's circle) whatever the
    controller does.
    """
    r, b, d = plant.wheel_radius, plant.track_width, plant.cm_offset
    des = odometry.integrate(signals['qd_r'], signals['qd_l'], r, b, d, q_start=(0.0, 0.0))
    des_rates = odometry.integrate(signals['qd_r'], signals['qd_l'], r, b, d)
    enc = odometry.integrate(signals['q_r'], signals['q_l'], r, b, d, q_start=(0.0, 0.0))
    truth = np.column_stack([signals['x_truth'], signals['y_truth']])
    ep = np.hypot(*(des[:, :2] - enc[:, :2]).T)
    ep_truth = np.hypot(*(des[:, :2] - truth).T)
    ep_rates = np.hypot(*(des_rates[:, :2] - enc[:, :2]).T)
    signals.update(x_des=des[:, 0], y_des=des[:, 1], phi_des=des[:, 2], x_enc=enc[:, 0],
                   y_enc=enc[:, 1], phi_enc=enc[:, 2], E_p=ep, E_p_truth=ep_truth,
                   E_p_rates=ep_rates)
    tau = signals['norm_tau']
    out = {
        'rms_ep_m': _rms(ep),
        'max_ep_m': float(ep.max()),
        'rms_ep_truth_m': _rms(ep_truth),
        'max_ep_truth_m': float(ep_truth.max()),
        'rms_ep_rates_m': _rms(ep_rates),
        'rms_tau_nm': _rms(tau),
        'max_tau_nm': float(tau.max()),
        'rms_e_rad': _rms(signals['norm_e']),
        'duration_s': float(signals['t'][-1] + (signals['t'][1] - signals['t'][0])
                            if len(signals['t']) > 1 else 0.0),
        'samples': int(len(signals['t'])),
    }
    # chattering: zero crossings of each wheel's torque per second (the analysis' index), and
    # the ripple, RMS sample-to-sample change of tau over RMS tau
    t = signals['t']
    span = max(float(t[-1] - t[0]), 1e-9)
    crossings = 0
    ripple = 0.0
    for name in ('tau_r', 'tau_l'):
        x = signals[name]
        sign = np.sign(x[x != 0.0])
        crossings += int(np.count_nonzero(sign[1:] != sign[:-1]))
        ripple += float(np.mean(np.square(np.diff(x)))) if x.size > 1 else 0.0
    out['chatter_hz'] = crossings / 2.0 / span
    out['tau_ripple'] = math.sqrt(ripple) / out['rms_tau_nm'] if out['rms_tau_nm'] > 0 else 0.0
    half = t >= t[-1] / 2.0
    out['rms_ep_last_half_m'] = _rms(ep[half])
    for name in ('theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma', 'K'):
        if name in signals and np.isfinite(signals[name]).any():
            out[f'final_{name}'] = float(signals[name][-1])
    return out


def run(controller: dict[str, Any], simulator: dict[str, Any], duration: float) -> \
        ExperimentResult:
    """
    Run one closed-loop experiment of ``duration`` seconds.

    Parameters
    ----------
    controller, simulator : dict
        Flat parameters of ``asrc_controller`` and ``asrc_simulator`` (see ``schema``).
    duration : float
        Seconds of simulated time (> 0).

    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
            or not math.isfinite(duration) or duration <= 0.0:
        raise ParameterError('duration', duration, 'must be a finite number of seconds > 0')
    plant_params = PlantParams.from_values(simulator)
    ctrl = Controller(controller, wheel_radius=plant_params.wheel_radius,
                      track_width=plant_params.track_width)
    plant = Pioneer3(plant_params)
    period = ctrl.period
    n = max(1, int(round(duration / period)))
    law = ctrl.law
    n_theta = len(getattr(law.state, 'theta_hat', ()))
    cols: dict[str, list] = {name: [] for name in (
        't', 'qd_r', 'qd_l', 'qd_dot_r', 'qd_dot_l', 'q_r', 'q_l', 'q_dot_r', 'q_dot_l',
        'q_true_r', 'q_true_l', 'q_dot_true_r', 'q_dot_true_l', 'e_r', 'e_l', 'e_dot_r',
        'e_dot_l', 'e_f_r', 'e_f_l', 'norm_e', 'norm_e_f', 'norm_xi', 'tau_r', 'tau_l',
        'norm_tau', 'theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma', 'rho_hat', 'K',
        'branch', 'clipped', 'payload_on', 'payload_x', 'mass', 'x_truth', 'y_truth',
        'phi_truth', 'slip_r', 'slip_l')}
    nan = math.nan
    is_asrc = isinstance(law, AsrcLaw)
    is_asmc = isinstance(law, AsmcLaw)
    omega = law.params.Omega if not isinstance(law, PidLaw) else [[1.0, 0.0], [0.0, 1.0]]
    append = {k: v.append for k, v in cols.items()}
    for k in range(n):
        t = k * period
        q, q_dot = plant.measure()
        # the gains the law used for this sample are the ones before its update
        st = law.state
        if is_asrc:
            th = st.theta_hat
            append['theta_hat_0'](th[0])
            append['theta_hat_1'](th[1])
            append['theta_hat_2'](th[2] if n_theta > 2 else nan)
            append['gamma'](st.gamma)
            append['K'](nan)
        elif is_asmc:
            for name in ('theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma'):
                append[name](nan)
            append['K'](st.K)
        else:
            for name in ('theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma', 'K'):
                append[name](nan)
        tau = ctrl.compute(t, q, q_dot, period)
        st = law.state
        (qd, qd_dot, _) = ctrl.desired
        e, e_dot = ctrl.e, ctrl.e_dot
        if is_asrc:
            e_f = st.e_f
            append['rho_hat'](st.rho_hat)
            append['norm_e_f'](st.norm_e_f)
        else:
            e_f = [e_dot[0] + omega[0][0] * e[0] + omega[0][1] * e[1],
                   e_dot[1] + omega[1][0] * e[0] + omega[1][1] * e[1]]
            append['rho_hat'](nan)
            append['norm_e_f'](math.hypot(e_f[0], e_f[1]))
        append['t'](t)
        append['qd_r'](qd[0])
        append['qd_l'](qd[1])
        append['qd_dot_r'](qd_dot[0])
        append['qd_dot_l'](qd_dot[1])
        append['q_r'](q[0])
        append['q_l'](q[1])
        append['q_dot_r'](q_dot[0])
        append['q_dot_l'](q_dot[1])
        append['q_true_r'](plant.q[0])
        append['q_true_l'](plant.q[1])
        append['q_dot_true_r'](plant.w[0])
        append['q_dot_true_l'](plant.w[1])
        append['e_r'](e[0])
        append['e_l'](e[1])
        append['e_dot_r'](e_dot[0])
        append['e_dot_l'](e_dot[1])
        append['e_f_r'](e_f[0])
        append['e_f_l'](e_f[1])
        append['norm_e'](st.norm_e)
        append['norm_xi'](st.norm_xi)
        append['tau_r'](tau[0])
        append['tau_l'](tau[1])
        append['norm_tau'](math.hypot(tau[0], tau[1]))
        append['branch'](int(st.branch))
        append['clipped'](float(getattr(st, 'clipped', False)))
        pose = plant.pose
        append['x_truth'](pose.x)
        append['y_truth'](pose.y)
        append['phi_truth'](pose.phi)
        append['payload_on'](float(plant.payload_on))
        px = plant.payload_x
        append['payload_x'](px if px is not None else nan)
        append['mass'](plant.mass.m)
        plant.step(tau, period)
        append['slip_r'](plant.slip[0])
        append['slip_l'](plant.slip[1])
    signals = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    metrics = metrics_of(signals, plant_params)
    metrics['controller'] = law.kind  # type: ignore[assignment]
    return ExperimentResult(signals=signals, metrics=metrics)
