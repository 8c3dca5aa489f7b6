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
from .laws import AsmcLaw, AsrcLaw, Law, make_law
from .plant import Pioneer3, PlantParams
from .trajectories import Trajectory, make_trajectory

__all__ = ['Controller', 'CONTROLLER_SIGNALS', 'PLANT_SIGNALS', 'plant_record',
           'ExperimentResult', 'run', 'metrics_of', 'result_from_samples', 'result_from_arrays',
           'settling_band', 'settling_time']


#: signals of every controller sample, in the order of :meth:`Controller.record`
CONTROLLER_SIGNALS: tuple[str, ...] = (
    't', 'qd_r', 'qd_l', 'qd_dot_r', 'qd_dot_l', 'q_r', 'q_l', 'q_dot_r', 'q_dot_l',
    'e_r', 'e_l', 'e_dot_r', 'e_dot_l', 'e_f_r', 'e_f_l', 'norm_e', 'norm_e_f', 'norm_xi',
    'tau_r', 'tau_l', 'norm_tau', 'theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma',
    'rho_hat', 'K', 'branch', 'trigger_e_dot_e', 'trigger_theta', 'trigger_gamma', 'clipped',
)


class Controller:
    """
    The law, the trajectory and the torque limit of one controller, as the node holds them.

    ``compute(t, q, q_dot)`` is one sample: errors from the measured wheel state and the
    desired trajectory at ``t``, then the (limited) torque, the law advancing by the nominal
    period ``1 / rate_hz``. ``record()`` then gives that sample's signals
    (:data:`CONTROLLER_SIGNALS`; the adaptive gains are the ones the input was computed with,
    before the update).
    """

    def __init__(self, values: dict[str, Any], *, wheel_radius: float = 0.097,
                 track_width: float = 0.381) -> None:
        kind = values.get('controller', 'asrc')
        limit = values.get('torque_limit', 0.0)
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) \
                or not (limit >= 0.0 and math.isfinite(limit)):
            raise ParameterError('torque_limit', limit, 'must be a finite number >= 0')
        rate = values.get('rate_hz', 50.0)
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) \
                or not (rate > 0.0 and math.isfinite(rate)):
            raise ParameterError('rate_hz', rate, 'must be a finite number > 0')
        self.period = 1.0 / rate
        self.torque_limit = float(limit)
        self.law: Law = make_law(kind, dict(values))
        self.trajectory: Trajectory = make_trajectory(values, wheel_radius=wheel_radius,
                                                      track_width=track_width)
        nan = math.nan
        self._record = [nan] * len(CONTROLLER_SIGNALS)

    def update_from(self, other: 'Controller') -> None:
        """Take ``other``'s parameters from the next sample on, keeping the adaptive state."""
        self.law.set_params(other.law.params)
        self.trajectory = other.trajectory
        self.torque_limit = other.torque_limit

    def compute(self, t: float, q, q_dot) -> list[float]:
        """One sample at time ``t`` from measured wheel angles ``q`` and rates ``q_dot``."""
        qd, qd_dot, _ = self.trajectory.sample(t)
        e = [q[0] - qd[0], q[1] - qd[1]]
        e_dot = [q_dot[0] - qd_dot[0], q_dot[1] - qd_dot[1]]
        law = self.law
        st = law.state
        nan = math.nan
        if isinstance(law, AsrcLaw):
            th = st.theta_hat
            gains, k_gain = (th[0], th[1], th[2] if len(th) > 2 else nan, st.gamma), nan
        elif isinstance(law, AsmcLaw):
            gains, k_gain = (nan, nan, nan, nan), st.K
        else:
            gains, k_gain = (nan, nan, nan, nan), nan
        tau = law.step(e, e_dot, self.period)
        lim = self.torque_limit
        if lim > 0.0:
            tau = [min(max(x, -lim), lim) for x in tau]
        st = law.state
        if isinstance(law, AsrcLaw):
            e_f, rho, trig, clipped = st.e_f, st.rho_hat, st.triggers, st.clipped
        else:
            om = law.params.Omega if isinstance(law, AsmcLaw) else ((1.0, 0.0), (0.0, 1.0))
            e_f = [e_dot[0] + om[0][0] * e[0] + om[0][1] * e[1],
                   e_dot[1] + om[1][0] * e[0] + om[1][1] * e[1]]
            rho, trig, clipped = nan, (False, False, False), getattr(st, 'clipped', False)
        self._record = [
            t, qd[0], qd[1], qd_dot[0], qd_dot[1], q[0], q[1], q_dot[0], q_dot[1],
            e[0], e[1], e_dot[0], e_dot[1], e_f[0], e_f[1], st.norm_e,
            math.hypot(e_f[0], e_f[1]), st.norm_xi, tau[0], tau[1], math.hypot(tau[0], tau[1]),
            *gains, rho, k_gain, float(int(st.branch)), float(trig[0]), float(trig[1]), float(trig[2]),
            float(clipped)]
        return tau

    def record(self) -> list[float]:
        """The signals of the last sample, in the order of :data:`CONTROLLER_SIGNALS`."""
        return self._record


#: signals of the plant recorded with every sample
PLANT_SIGNALS: tuple[str, ...] = (
    'q_true_r', 'q_true_l', 'q_dot_true_r', 'q_dot_true_l', 'x_truth', 'y_truth',
    'phi_truth', 'payload_on', 'payload_x', 'mass', 'slip_r', 'slip_l')


def plant_record(plant: Pioneer3) -> list[float]:
    """The plant's signals (:data:`PLANT_SIGNALS`) at its current time."""
    pose = plant.pose
    px = plant.payload_x
    return [plant.q[0], plant.q[1], plant.w[0], plant.w[1], pose.x, pose.y, pose.phi,
            float(plant.payload_on), px if px is not None else math.nan, plant.mass.m,
            plant.slip[0], plant.slip[1]]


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


def result_from_samples(states: dict, truth: dict, plant: PlantParams,
                        n: int | None = None, band: float | None = None) -> ExperimentResult:
    """
    Signals and metrics from recorded samples, keyed by their stamps.

    ``states`` maps a stamp to the values of :data:`CONTROLLER_SIGNALS` (as the controller's
    ``~/state`` carries them), ``truth`` a stamp to the ground-truth ``(x, y, phi)``; the first
    ``n`` stamps are used (all by default); ``band`` as :func:`metrics_of`. Shared by
    ``asrc_experiment`` and ``asrc_analyze``.
    """
    width = len(CONTROLLER_SIGNALS)
    keys = list(states)
    table = np.array([states[k][:width] for k in keys], dtype=float).reshape(-1, width)
    t_keys = list(truth)
    poses = np.array([truth[k] for k in t_keys], dtype=float).reshape(-1, 3)
    return result_from_arrays(np.array(keys), table, np.array(t_keys), poses, plant, n, band)


def _last_of_each(stamps: np.ndarray) -> np.ndarray:
    """Indices that sort ``stamps``, keeping the last sample of a repeated stamp."""
    order = np.argsort(stamps, kind='stable')
    s = stamps[order]
    return order[np.r_[s[1:] != s[:-1], True]] if len(s) else order


def result_from_arrays(stamps: np.ndarray, table: np.ndarray, truth_stamps: np.ndarray,
                       poses: np.ndarray, plant: PlantParams, n: int | None = None,
                       band: float | None = None) -> ExperimentResult:
    """
    :func:`result_from_samples` on arrays: ``table`` has one row of
    :data:`CONTROLLER_SIGNALS` per entry of ``stamps``, ``poses`` one ``(x, y, phi)`` per
    entry of ``truth_stamps``; in any order, a repeated stamp's last sample counts, a
    sample without ground truth gets NaN.
    """
    width = len(CONTROLLER_SIGNALS)
    idx = _last_of_each(np.asarray(stamps))[:n]
    table = np.asarray(table, dtype=float).reshape(-1, width)[idx]
    signals = {name: table[:, i].copy() for i, name in enumerate(CONTROLLER_SIGNALS)}
    st = np.asarray(stamps)[idx]
    t_idx = _last_of_each(np.asarray(truth_stamps))
    ts = np.asarray(truth_stamps)[t_idx]
    pose = np.full((len(st), 3), math.nan)
    if len(ts):
        at = np.minimum(np.searchsorted(ts, st), len(ts) - 1)
        hit = ts[at] == st
        pose[hit] = np.asarray(poses, dtype=float).reshape(-1, 3)[t_idx][at[hit]]
    signals.update(x_truth=pose[:, 0], y_truth=pose[:, 1], phi_truth=pose[:, 2])
    return ExperimentResult(signals=signals, metrics=metrics_of(signals, plant, band))


def settling_band(controller: dict[str, Any] | None) -> float | None:
    """
    The ball the law's filtered error settles into: ``varpi`` (ASRC, B_varpi, where the gains
    are held) or ``epsilon`` (ASMC, ``||s|| < epsilon``, where K decays); None for PID or
    unknown parameters.
    """
    if not controller:
        return None
    kind = controller.get('controller', 'asrc')
    value = controller.get({'asrc': 'varpi', 'asmc': 'epsilon'}.get(kind, ''))
    return float(value) if isinstance(value, (int, float)) and value > 0 else None


def settling_time(t: np.ndarray, norm_e_f: np.ndarray, band: float | None) -> float | None:
    """
    The first sample time from which ``||e_f|| < band`` holds to the end of the run; None if
    the run ends outside the band (or there is no band).
    """
    if band is None or not len(t):
        return None
    outside = np.flatnonzero(~(norm_e_f < band))
    if not len(outside):
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else None


def metrics_of(signals: dict[str, np.ndarray], plant: PlantParams,
               band: float | None = None) -> dict[str, float]:
    """
    The paper's metrics from a run's signals, as Section III defines them.

    ``E_p``: distance of the desired and actual ``(x_c, y_c)``, both through eq. (S) from the
    start pose where the wheels read 0: the desired pose from ``q^d`` (its rates, after the
    initial offset ``q^d(t0)`` has moved the desired robot ahead), the actual from the
    encoder-measured wheel motion, as the paper; ``E_p_truth`` against the ground-truth pose.

    ``E_p_rates`` is the other reading of the paper: both poses integrated from the same start
    pose by the rates alone, so the initial offset is built in: perfect wheel tracking gives
    ``E_p_rates -> r_w pi/10 = 3.05 cm`` on the paper's circle, and a lag cancels part of it.

    ``settling_s``: the time from which ``||e_f||`` stays inside ``band`` (see
    :func:`settling_band`) to the end; None when it ends outside or there is no band.
    ``chatter_hz``: sign changes of the wheel torques per second (mean of the two wheels).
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
    out['settling_s'] = settling_time(t, signals['norm_e_f'], band)  # type: ignore[assignment]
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
    rows = []
    for k in range(n):
        q, q_dot = plant.measure()
        before = plant_record(plant)
        tau = ctrl.compute(k * period, q, q_dot)
        plant.step(tau, period)
        before[-2:] = plant.slip                 # the slip of the period that tau drove
        rows.append(ctrl.record() + before)
    names = CONTROLLER_SIGNALS + PLANT_SIGNALS
    table = np.array(rows, dtype=float)
    signals = {name: table[:, i] for i, name in enumerate(names)}
    metrics = metrics_of(signals, plant_params, settling_band(controller))
    metrics['controller'] = ctrl.law.kind  # type: ignore[assignment]
    return ExperimentResult(signals=signals, metrics=metrics)
