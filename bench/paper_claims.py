"""
The paper's claim C4 judged on one ASMC run, as ``test/test_paper.py`` judges it.

Shared by ``crosscheck.py`` and ``calibration_map.py``.
"""

from __future__ import annotations

import numpy as np


def asmc_phases(signals, eps: float) -> tuple[bool, float, float, float]:
    """Return (C4 holds, the overestimation [s], when ||s|| enters and leaves epsilon [s]).

    Overestimation: from the peak of ||s|| until ||s|| < epsilon, ||s|| falls and K grows, for
    at least 0.5 s. Underestimation: once ||s|| < epsilon, K falls at every sample until
    ||s|| >= epsilon again, for more than 20 s.
    """
    t, K, ns = signals['t'], signals['K'], signals['norm_e_f']
    if not np.any(ns < eps) or int(np.argmax(ns < eps)) < 2:
        return False, 0.0, 0.0, 0.0
    k_in = int(np.argmax(ns < eps))
    k_peak = int(np.argmax(ns[:k_in]))
    over = float(t[k_in] - t[k_peak])
    over_ok = over >= 0.5 and np.all(np.diff(ns[k_peak:k_in]) < 0) and \
        np.all(np.diff(K[k_peak:k_in + 1]) > 0)
    rest = ns[k_in:] >= eps
    k_out = k_in + int(np.argmax(rest)) if rest.any() else len(t) - 1
    under_ok = t[k_out] - t[k_in] > 20.0 and np.all(np.diff(K[k_in:k_out + 1]) < 0)
    return bool(over_ok and under_ok), over, float(t[k_in]), float(t[k_out])
