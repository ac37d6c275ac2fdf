"""Time-series results shared by every runner (monolithic, in-process co-simulation, ROS)."""

from __future__ import annotations

import csv
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

# column name -> unit; the CSV writes them in this order
COLUMNS = {
    "time_s": "s",
    "vehicle_position_m": "m",
    "vehicle_speed_m_s": "m/s",
    "vehicle_accel_m_s2": "m/s^2",
    "jerk_m_s3": "m/s^3",
    "engine_speed_rad_s": "rad/s",
    "clutch_drum_speed_rad_s": "rad/s",
    "clutch1_disc_speed_rad_s": "rad/s",
    "clutch2_disc_speed_rad_s": "rad/s",
    "clutch1_torque_n_m": "N m",
    "clutch2_torque_n_m": "N m",
    "clutch1_locked": "-",
    "clutch2_locked": "-",
    "engine_torque_n_m": "N m",
    "throttle": "-",
    "half_shaft_torque_n_m": "N m",
    "housing_moment_n_m": "N m",
    "mount_left_fx_n": "N", "mount_left_fy_n": "N", "mount_left_fz_n": "N",
    "mount_right_fx_n": "N", "mount_right_fy_n": "N", "mount_right_fz_n": "N",
    "mount_rear_fx_n": "N", "mount_rear_fy_n": "N", "mount_rear_fz_n": "N",
    "mount_total_fx_n": "N", "mount_total_fy_n": "N", "mount_total_fz_n": "N",
    "powertrain_x_m": "m", "powertrain_y_m": "m", "powertrain_z_m": "m",
    "powertrain_rx_rad": "rad", "powertrain_ry_rad": "rad", "powertrain_rz_rad": "rad",
}


@dataclass
class SimResult:
    """Sampled signals of one run (each array shape (n_samples,)) plus run facts."""

    scenario: str
    mount: str
    signals: dict
    wall_time_s: float = 0.0
    compile_time_s: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return self.signals["time_s"]

    @property
    def sim_time_s(self) -> float:
        return float(self.signals["time_s"][-1] - self.signals["time_s"][0])


def stack_rows(rows: list[dict]) -> dict:
    """List of per-sample dicts -> dict of arrays in ``COLUMNS`` order."""
    return {k: np.array([r[k] for r in rows], dtype=float) for k in COLUMNS}


def write_csv_atomic(path: str, signals: dict) -> None:
    """Write the time series as CSV (header with units) via a temp file and rename."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".csv", dir=d)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"{k} [{u}]" for k, u in COLUMNS.items()])
            cols = [signals[k] for k in COLUMNS]
            for i in range(len(cols[0])):
                w.writerow([f"{c[i]:.9g}" for c in cols])
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_csv(path: str) -> dict:
    """Read a CSV written by :func:`write_csv_atomic` back into arrays keyed by column name."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        names = [h.split(" [")[0] for h in header]
        data = np.array([[float(v) for v in row] for row in r])
    return {n: data[:, i] for i, n in enumerate(names)}


def write_json_atomic(path: str, obj) -> None:
    import json

    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=d)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(obj, fh, indent=2)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
