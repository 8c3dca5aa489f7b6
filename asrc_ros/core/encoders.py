"""
Incremental joint encoders as a robot's firmware reads them, shared by the plants.

An encoder of ``counts_per_turn`` counts reads ``floor(q counts_per_turn / 2 pi)``; the
angle it reports is that count times ``2 pi / counts_per_turn``. The rate is the count
difference over the latest interval between readings that is at least ``window`` long
(shorter only at the start), divided by its length; zero at the first reading, the joint at
rest. Read once per control period with ``window`` one period, that is the count difference
of the last period.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Sequence

__all__ = ['Encoders']


class Encoders:
    """The encoders of a plant's joints (see the module docstring)."""

    def __init__(self, counts_per_turn: float, window: float, n: int = 2) -> None:
        self.per_rad = counts_per_turn / (2.0 * math.pi)
        self.window = window
        self.n = n
        self.reset()

    def reset(self) -> None:
        """Forget every earlier reading."""
        self._hist: deque[tuple[float, tuple[int, ...]]] = deque()
        self._rates = [0.0] * self.n

    def counts(self, q: Sequence[float]) -> tuple[int, ...]:
        """Return the counts of the joint angles ``q`` [rad]."""
        c = self.per_rad
        return tuple(math.floor(x * c) for x in q)

    def read(self, t: float, q: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Report the encoders' angles and rates at time ``t`` for the true angles ``q``."""
        counts = self.counts(q)
        rad = 1.0 / self.per_rad
        hist = self._hist
        window = self.window - 1e-9
        while len(hist) > 1 and t - hist[1][0] >= window:
            hist.popleft()                      # hist[0]: the latest reading old enough
        if hist and t > hist[0][0]:
            t0, c0 = hist[0]
            self._rates = [(c - b) * rad / (t - t0) for c, b in zip(counts, c0)]
        if not hist or t > hist[-1][0]:
            hist.append((t, counts))
        return tuple(c * rad for c in counts), tuple(self._rates)
