"""Scenario driver: the pedal profile of a scenario (piecewise linear in time)."""

from __future__ import annotations

import numpy as np

from ..params.schema import DriverParams


class PedalProfile:
    """Pedal position 0..1 as a piecewise-linear function of time [s] (held beyond the ends)."""

    def __init__(self, params: DriverParams):
        pts = np.asarray(params.pedal, float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 1:
            raise ValueError("driver.pedal: expected [[time_s, pedal], ...]")
        if np.any(np.diff(pts[:, 0]) < 0):
            raise ValueError("driver.pedal: times must not decrease")
        self.t = pts[:, 0]
        self.v = pts[:, 1]

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.t, self.v))
