"""
Validation of parameter values, shared by the laws, the plant and the trajectories.

Every check raises :class:`~asrc_ros.core.errors.ParameterError` naming the parameter, the
offending value and the constraint.
"""

from __future__ import annotations

import math
from typing import Sequence, Union

import numpy as np

from .errors import ParameterError

__all__ = ['number', 'vector', 'matrix', 'GainMatrix']

GainMatrix = Union[float, Sequence[float], Sequence[Sequence[float]]]

_REAL = (int, float, np.floating, np.integer)


def number(name: str, value, *, positive: bool = False, nonnegative: bool = False,
           at_most: float | None = None, integer: bool = False) -> float:
    """A finite real number, optionally > 0, >= 0, <= ``at_most`` or whole."""
    if isinstance(value, bool) or not isinstance(value, _REAL):
        raise ParameterError(name, value, 'must be a number')
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, 'must be finite')
    if positive and value <= 0.0:
        raise ParameterError(name, value, 'must be > 0')
    if nonnegative and value < 0.0:
        raise ParameterError(name, value, 'must be >= 0')
    if at_most is not None and value > at_most:
        raise ParameterError(name, value, f'must be <= {at_most:g}')
    if integer and value != int(value):
        raise ParameterError(name, value, 'must be a whole number')
    return value


def vector(name: str, value, n: int | None, *, positive: bool = False,
           nonnegative: bool = False) -> tuple[float, ...]:
    """
    ``n`` finite numbers; a scalar or a one-entry list is broadcast to ``n``.

    ``n = None`` accepts any non-empty list.
    """
    if isinstance(value, _REAL) and not isinstance(value, bool):
        items = [value] * (n or 1)
    else:
        try:
            items = list(value)
        except TypeError:
            raise ParameterError(name, value, f'must be a number or a list of {n or "some"} '
                                              'numbers') from None
        if n is not None and len(items) == 1:
            items = items * n
        if not items:
            raise ParameterError(name, value, 'must not be empty')
        if n is not None and len(items) != n:
            raise ParameterError(name, value, f'must have 1 or {n} entries, not {len(items)}')
    out = []
    for item in items:
        if isinstance(item, bool) or not isinstance(item, _REAL) or not math.isfinite(item):
            raise ParameterError(name, value, 'every entry must be a finite number')
        if positive and item <= 0.0:
            raise ParameterError(name, value, 'every entry must be > 0')
        if nonnegative and item < 0.0:
            raise ParameterError(name, value, 'every entry must be >= 0')
        out.append(float(item))
    return tuple(out)


def matrix(name: str, value: GainMatrix, n: int) -> list[list[float]]:
    """
    A symmetric positive definite ``n x n`` matrix from a scalar, a diagonal or a full matrix.

    A scalar ``c`` means ``c I``; ``n`` numbers the diagonal; ``n*n`` numbers (flat, row-major,
    as a ROS double array) or ``n`` rows of ``n`` numbers a full matrix.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, 'must be a number, a diagonal or an n x n matrix') \
            from None
    if arr.ndim == 0 or arr.size == 1:
        mat = np.eye(n) * float(arr.reshape(-1)[0])
    elif arr.ndim == 1 and arr.size == n:
        mat = np.diag(arr)
    elif arr.size == n * n and (arr.ndim == 1 or arr.shape == (n, n)):
        mat = arr.reshape(n, n)
    else:
        raise ParameterError(
            name, value, f'must have 1 (scalar), {n} (diagonal) or {n * n} (full) entries')
    if not np.all(np.isfinite(mat)):
        raise ParameterError(name, value, 'must be finite')
    if not np.allclose(mat, mat.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(mat).max()))):
        raise ParameterError(name, value, 'must be symmetric')
    lam_min = float(np.linalg.eigvalsh(mat).min())
    if lam_min <= 0.0:
        raise ParameterError(
            name, value, f'must be positive definite (smallest eigenvalue {lam_min:.6g} <= 0)')
    return mat.tolist()
