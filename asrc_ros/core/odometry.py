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
wheel increment. Both the online (:class:`Odometry`) and the vectorized (:func:`integrate`)
forms use that exact-arc update, so they agree to rounding.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ['Pose', 'Odometry', 'integrate', 's_matrix', 'arc_factor', 'yaw_from_quaternion']


class Pose(NamedTuple):
    """Pose of the reference point ``(x_c, y_c)`` and heading ``phi``."""

    x: float
    y: float
    phi: float


def arc_factor(half_dphi: float) -> float:
    """``sin(h) / h``: chord over arc length of an arc turning by ``2 h``."""
    if abs(half_dphi) < 1e-4:
        h2 = half_dphi * half_dphi
        return 1.0 - h2 / 6.0 + h2 * h2 / 120.0
    return math.sin(half_dphi) / half_dphi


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

    def update(self, dq_r: float, dq_l: float) -> Pose:
        """Advance by wheel increments ``dq_r``, ``dq_l`` [rad]; return the new pose."""
        ds = 0.5 * self.r * (dq_r + dq_l)
        dphi = self.r * (dq_r - dq_l) / self.b
        chord = ds * arc_factor(0.5 * dphi)
        mid = self.phi + 0.5 * dphi
        self.x += chord * math.cos(mid)
        self.y += chord * math.sin(mid)
        self.phi += dphi
        return self.pose

    @property
    def pose(self) -> Pose:
        """Current pose of the reference point."""
        return Pose(self.x + self.d * math.cos(self.phi), self.y + self.d * math.sin(self.phi),
                    self.phi)


def integrate(q_r: np.ndarray, q_l: np.ndarray, r: float, b: float, d: float,
              pose0: Pose = Pose(0.0, 0.0, 0.0),
              q_start: tuple[float, float] | None = None) -> np.ndarray:
    """
    Poses along a series of wheel angles, vectorized; row ``k`` is the pose after sample ``k``.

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
    q_r = np.asarray(q_r, dtype=float)
    q_l = np.asarray(q_l, dtype=float)
    start_r, start_l = (q_r[0], q_l[0]) if q_start is None else q_start
    dq_r = np.diff(q_r, prepend=start_r)
    dq_l = np.diff(q_l, prepend=start_l)
    ds = 0.5 * r * (dq_r + dq_l)
    dphi = r * (dq_r - dq_l) / b
    phi = pose0.phi + np.cumsum(dphi)
    mid = phi - 0.5 * dphi
    chord = ds * np.sinc(dphi / (2.0 * np.pi))        # sin(dphi/2) / (dphi/2)
    x = pose0.x + np.cumsum(chord * np.cos(mid))
    y = pose0.y + np.cumsum(chord * np.sin(mid))
    return np.column_stack([x + d * np.cos(phi), y + d * np.sin(phi), phi])
