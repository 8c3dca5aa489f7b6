"""
The paper's published numbers, in one place: Table 3 (Section III-B).

RMS E_p [m] and RMS ||tau|| (the paper's torque units) of ASRC1 (initial gains 20) for each
varpi of the sweep. ``asrc_run --paper`` and ``asrc_analyze`` compare with them.
"""

from __future__ import annotations

__all__ = ['TABLE3']

#: varpi -> (RMS E_p [m], RMS ||tau||)
TABLE3: dict[float, tuple[float, float]] = {0.5: (0.053, 89.78), 0.3: (0.0421, 75.46),
                                            0.1: (0.0362, 67.13)}
