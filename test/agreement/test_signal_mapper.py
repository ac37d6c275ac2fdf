"""The one signal mapper (dct_mount_sim/signals.py) both solvers build their result rows with."""

from __future__ import annotations

import numpy as np
import pytest

from dct_mount_sim.results import COLUMNS
from dct_mount_sim.signals import MOUNT_COLUMNS, POWERTRAIN_COLUMNS, TOTAL_COLUMNS, signal_row

SCALARS = [k for k in COLUMNS if k not in {*POWERTRAIN_COLUMNS, *TOTAL_COLUMNS, *sum(MOUNT_COLUMNS, ())}]


def _quantities():
    forces = [[10.0 * i + k for k in range(3)] for i in range(3)]
    return forces, [100.0, 101.0, 102.0], [200.0 + k for k in range(6)], {k: float(i) for i, k in enumerate(SCALARS)}


def test_places_every_quantity_under_its_column_in_order():
    forces, total, q, scalars = _quantities()
    row = signal_row(forces, total, q, **scalars)
    assert list(row) == list(COLUMNS)
    assert row["mount_right_fz_n"] == 12.0 and row["mount_rear_fx_n"] == 20.0
    assert row["mount_total_fy_n"] == 101.0 and row["powertrain_ry_rad"] == 204.0
    assert row["jerk_m_s3"] == scalars["jerk_m_s3"]


def test_arrays_pass_through_unchanged():
    forces, total, q, scalars = _quantities()
    blocks = {k: np.full(4, v) for k, v in scalars.items()}
    row = signal_row(np.ones((3, 3, 4)), np.zeros((3, 4)), np.arange(24.0).reshape(6, 4), **blocks)
    assert row["time_s"] is blocks["time_s"]
    np.testing.assert_array_equal(row["powertrain_z_m"], [8.0, 9.0, 10.0, 11.0])


def test_missing_or_unknown_column_is_named():
    forces, total, q, scalars = _quantities()
    del scalars["throttle"]
    with pytest.raises(ValueError, match=r"missing columns \['throttle'\], unknown columns \[\]"):
        signal_row(forces, total, q, **scalars)
    with pytest.raises(ValueError, match=r"unknown columns \['throttle_pct'\]"):
        signal_row(forces, total, q, throttle=0.0, throttle_pct=0.0, **scalars)
    with pytest.raises(ValueError):  # six powertrain coordinates, no fewer
        signal_row(forces, total, q[:5], throttle=0.0, **scalars)
