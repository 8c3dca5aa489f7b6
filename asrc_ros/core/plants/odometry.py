"""
Pose of the wheeled robot from wheel motion through the kinematics ``S(q)`` of eq. (S).

``S(q)`` maps the wheel rates to the rates of the point ``(x_c, y_c)`` at distance ``d`` ahead of
the axle midpoint and of the heading ``phi``::

    x_c_dot = (r/b)((b/2) cos phi - d sin phi) theta_r_dot
              + (r/b)((b/2) cos phi + d sin phi) theta_l_dot
    y_c_dot = (r/b)((b/2) sin phi + d cos phi) theta_r_dot
              + (r/b)((b/2) sin phi - d cos phi) theta_l_dot
    phi_dot = (r/b)(theta_r_dot - theta_l_dot)

The ``d`` terms integrate in closed form (``-d phi_dot sin phi = d/dt (d cos phi)``), so the
point is the axle midpoint plus ``d (cos phi, sin phi)``; the midpoint moves on an arc for each
wheel increment, its heading's ``(cos, sin)`` turned along by the half-turn (no sine or
cosine a sample). The online (:class:`Odometry`) and the batch (:func:`integrate`) forms are
one exact-arc update, ``arc_step``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..kernels.kernel import Kernel

__all__ = ['Pose', 'Odometry', 'integrate', 'ep_series', 's_matrix', 'yaw_from_quaternion']


class Pose(NamedTuple):
    """Pose of the reference point ``(x_c, y_c)`` and heading ``phi``."""

    x: float
    y: float
    phi: float


#: the Taylor coefficients of sin(x) / x and cos(x) in x^2 (multiplied: a division costs more)
_S1, _S2, _S3 = 1.0 / 6.0, 1.0 / 120.0, 1.0 / 5040.0
_C1, _C2, _C3 = 0.5, 1.0 / 24.0, 1.0 / 720.0
#: the half-turns within which the series hold (to 1e-18)
SERIES_HALF = 0.02


def half_turn_series(half: float) -> tuple[float, float, float]:
    """Return ``(cos, sin, sin(x) / x)`` of ``half`` by their series (1e-18 within 0.02)."""
    hh = half * half
    sinc = 1.0 - hh * (_S1 - hh * (_S2 - hh * _S3))
    return 1.0 - hh * (_C1 - hh * (_C2 - hh * _C3)), half * sinc, sinc


def half_turn(half: float) -> tuple[float, float, float]:
    """Return ``(cos, sin, sin(x) / x)`` of ``half``: the series within 0.02, libm's beyond."""
    if -SERIES_HALF < half < SERIES_HALF:
        return half_turn_series(half)
    c_half, s_half = math.cos(half), math.sin(half)
    return c_half, s_half, s_half / half


def yaw_from_quaternion(z: float, w: float) -> float:
    """Heading of a planar orientation quaternion ``(0, 0, z, w)``."""
    return 2.0 * math.atan2(z, w)


def s_matrix(phi: float, r: float, b: float, d: float) -> np.ndarray:
    """Return the 5 x 2 matrix ``S(q)`` of eq. (S): ``q_dot = S(q) [theta_r_dot, theta_l_dot]``."""
    c, s = math.cos(phi), math.sin(phi)
    k = r / b
    return np.array([
        [k * (b / 2 * c - d * s), k * (b / 2 * c + d * s)],
        [k * (b / 2 * s + d * c), k * (b / 2 * s - d * c)],
        [k, -k],
        [1.0, 0.0],
        [0.0, 1.0],
    ])


class Odometry:
    """
    Online odometry from wheel increments, for the point ``d`` ahead of the axle midpoint.

    Parameters
    ----------
    r, b, d : float
        Wheel radius, track width and reference-point offset [m].
    pose0 : Pose
        Initial pose of the axle midpoint (``x, y``) and heading.

    """

    def __init__(self, r: float, b: float, d: float, pose0: Pose = Pose(0.0, 0.0, 0.0)) -> None:
        self.r, self.b, self.d = r, b, d
        self.x, self.y, self.phi = pose0
        self.c, self.s = math.cos(self.phi), math.sin(self.phi)

    def update(self, dq_r: float, dq_l: float) -> Pose:
        """Advance by wheel increments ``dq_r``, ``dq_l`` [rad]; return the new pose."""
        self.x, self.y, self.phi, self.c, self.s = arc_step(
            self.x, self.y, self.phi, self.c, self.s, dq_r, dq_l, self.r, self.b)
        return self.pose

    @property
    def pose(self) -> Pose:
        """Current pose of the reference point."""
        return Pose(self.x + self.d * self.c, self.y + self.d * self.s, self.phi)


def arc_step(x: float, y: float, phi: float, c: float, s: float, dq_r: float, dq_l: float,
             r: float, b: float) -> tuple[float, float, float, float, float]:
    """
    Return the axle midpoint's pose after wheel increments ``dq_r, dq_l``: an exact arc.

    ``(c, s)`` is the heading's ``(cos phi, sin phi)``, carried along: turned by the half-turn
    to the arc's middle (the chord's direction) and again to its end, by the half-turn's
    series within :data:`SERIES_HALF` (exact to 1e-18) and the C library's beyond, as the
    plant's ground truth turns it. Returns ``(x, y, phi, c, s)``; the heading ``phi`` is the
    sum of the turns, and ``(c, s)`` stays on it to rounding (1.7e-13 after 200,000 steps).
    """
    ds = 0.5 * r * (dq_r + dq_l)
    dphi = r * (dq_r - dq_l) / b                              # eq. (S): phi_dot
    c_half, s_half, sinc = half_turn(0.5 * dphi)
    chord = ds * sinc
    c_mid, s_mid = c * c_half - s * s_half, s * c_half + c * s_half
    return x + chord * c_mid, y + chord * s_mid, phi + dphi, \
        c_mid * c_half - s_mid * s_half, s_mid * c_half + c_mid * s_half


def _poses(q_r, q_l, start_r: float, start_l: float, r: float, b: float, d: float, x: float,
           y: float, phi: float, out) -> None:
    """Write into ``out`` the reference point's pose after each sample (:func:`integrate`)."""
    prev_r, prev_l = start_r, start_l
    c, s = math.cos(phi), math.sin(phi)
    for k in range(len(q_r)):
        x, y, phi, c, s = arc_step(x, y, phi, c, s, q_r[k] - prev_r, q_l[k] - prev_l, r, b)
        prev_r, prev_l = q_r[k], q_l[k]
        out[k, 0] = x + d * c
        out[k, 1] = y + d * s
        out[k, 2] = phi


#: the poses along a run, compiled with numba when it is there
POSES = Kernel(_poses, helpers=(half_turn_series, half_turn, arc_step),
               warm=(np.zeros(1), np.zeros(1)) + (1.0,) * 8 + (np.zeros((1, 3)),))


def _ep_series(qd_r, qd_l, q_r, q_l, x_truth, y_truth, r: float, b: float, d: float,
               out) -> None:
    """
    Write the wheeled robot's metric series after each sample into the rows of ``out``.

    In one pass, the three odometries of :func:`~asrc_ros.core.loop.experiment.metrics_of`, each
    :func:`integrate`'s (the same arcs, so the same floats): the desired pose from ``q^d``
    with the wheels at 0 at the start (rows 0-2: ``x_des, y_des, phi_des``), the encoders'
    from 0 (rows 3-5), and the desired pose by ``q^d``'s rates alone; then the distances
    ``E_p`` (desired - encoders), ``E_p_truth`` (desired - ``x_truth, y_truth``) and
    ``E_p_rates`` (the rates' pose - encoders) in rows 6-8.
    """
    xd = yd = pd = xe = ye = pe = xr = yr = pr = 0.0
    cd = ce = cr = 1.0                                     # the headings' (cos, sin)
    sd = se = sr = 0.0
    des_r, des_l, enc_r, enc_l = 0.0, 0.0, 0.0, 0.0       # the wheels at 0 at the start
    rate_r, rate_l = qd_r[0], qd_l[0]       # the rates' pose: from q^d(t0), no move at k = 0
    for k in range(len(q_r)):
        xd, yd, pd, cd, sd = arc_step(xd, yd, pd, cd, sd, qd_r[k] - des_r, qd_l[k] - des_l,
                                      r, b)
        xr, yr, pr, cr, sr = arc_step(xr, yr, pr, cr, sr, qd_r[k] - rate_r,
                                      qd_l[k] - rate_l, r, b)
        xe, ye, pe, ce, se = arc_step(xe, ye, pe, ce, se, q_r[k] - enc_r, q_l[k] - enc_l, r,
                                      b)
        des_r = rate_r = qd_r[k]
        des_l = rate_l = qd_l[k]
        enc_r, enc_l = q_r[k], q_l[k]
        x_des, y_des = xd + d * cd, yd + d * sd
        x_enc, y_enc = xe + d * ce, ye + d * se
        out[0, k], out[1, k], out[2, k] = x_des, y_des, pd
        out[3, k], out[4, k], out[5, k] = x_enc, y_enc, pe
        out[6, k] = math.hypot(x_des - x_enc, y_des - y_enc)
        out[7, k] = math.hypot(x_des - x_truth[k], y_des - y_truth[k])
        out[8, k] = math.hypot(xr + d * cr - x_enc, yr + d * sr - y_enc)


#: the metrics' series of a run in one compiled pass (three odometries and their distances:
#: 0.6 ms a 60 s run as three :func:`integrate` calls and numpy; 0.4 ms with the heading's
#: sin and cos from the C library each sample)
EP_SERIES = Kernel(_ep_series, helpers=(half_turn_series, half_turn, arc_step),
                   warm=(np.zeros(1),) * 6 + (1.0,) * 3 + (np.zeros((9, 1)),))


def ep_series(qd_r, qd_l, q_r, q_l, x_truth, y_truth, r: float, b: float,
              d: float) -> np.ndarray:
    """Return :func:`_ep_series`'s rows (9, n) for series of one length (see there)."""
    cols = [np.ascontiguousarray(c, dtype=float)
            for c in (qd_r, qd_l, q_r, q_l, x_truth, y_truth)]
    if any(c.shape != cols[0].shape or c.ndim != 1 for c in cols):
        raise ValueError(f'the series must be 1-D of one length, not {[c.shape for c in cols]}')
    out = np.empty((9, len(cols[0])))
    if len(cols[0]):
        EP_SERIES(*cols, float(r), float(b), float(d), out)
    return out


def integrate(q_r: np.ndarray, q_l: np.ndarray, r: float, b: float, d: float,
              pose0: Pose = Pose(0.0, 0.0, 0.0),
              q_start: tuple[float, float] | None = None) -> np.ndarray:
    """
    Poses along a series of wheel angles; row ``k`` is the pose after sample ``k``.

    The online update of :class:`Odometry`, sample after sample (compiled when numba is
    there).

    Parameters
    ----------
    q_r, q_l : array_like
        Wheel angles [rad]; only their increments matter.
    r, b, d : float
        Wheel radius, track width and reference-point offset [m].
    pose0 : Pose
        Initial pose of the axle midpoint.
    q_start : (float, float), optional
        Wheel angles at ``pose0``; row 0 then includes the move from ``q_start`` to the first
        sample. Default: the first sample (row 0 is ``pose0``).

    Returns
    -------
    ndarray, shape (len(q_r), 3)
        ``x_c, y_c, phi`` of the reference point.

    """
    q_r = np.ascontiguousarray(q_r, dtype=float)
    q_l = np.ascontiguousarray(q_l, dtype=float)
    if q_r.shape != q_l.shape or q_r.ndim != 1:
        raise ValueError(f'q_r and q_l must be 1-D of one length, not {q_r.shape} and '
                         f'{q_l.shape}')
    out = np.empty((len(q_r), 3))
    if not len(q_r):
        return out
    start_r, start_l = (q_r[0], q_l[0]) if q_start is None else q_start
    POSES(q_r, q_l, float(start_r), float(start_l), float(r), float(b), float(d),
          float(pose0.x), float(pose0.y), float(pose0.phi), out)
    return out
