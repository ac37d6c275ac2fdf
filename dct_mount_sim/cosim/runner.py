"""In-process co-simulation runner: the units of :mod:`.units`, the Jacobi tick rule, no ROS.

This is the reference the ROS node set must reproduce bit for bit: same units, same inputs
per tick (each input port reads the value its producer emitted in the previous tick).
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..params import Config
from ..results import SimResult, stack_rows
from .units import build_units, n_ticks


def producers(units: dict) -> dict:
    """Map output port name -> unit name (port names are unique across units)."""
    prod = {}
    for name, u in units.items():
        for p in u.outputs:
            if p.name in prod:
                raise ValueError(f"port '{p.name}' produced by both '{prod[p.name]}' and '{name}'")
            prod[p.name] = name
    return prod


def tick_rows(mount_out: dict, dl_prev: dict, engine_prev: dict, ctrl_prev: dict) -> dict:
    """One result row at t_n from the mount outputs of tick n and the driveline outputs of tick
    n-1 (both describe t_n)."""
    vs = mount_out["vehicle_state"]
    mf = mount_out["mount_forces"][1:].reshape(3, 3)
    tot = mount_out["mount_total"]
    pt = mount_out["powertrain_state"]
    js = dl_prev["joint_states"]
    cs = dl_prev["clutch_states"]
    row = {
        "time_s": vs[0], "vehicle_position_m": vs[1], "vehicle_speed_m_s": vs[2], "vehicle_accel_m_s2": vs[3],
        "jerk_m_s3": vs[4], "engine_speed_rad_s": js[16], "clutch_drum_speed_rad_s": js[19],
        "clutch1_disc_speed_rad_s": js[20], "clutch2_disc_speed_rad_s": js[24], "clutch1_torque_n_m": cs[2],
        "clutch2_torque_n_m": cs[7], "clutch1_locked": cs[3], "clutch2_locked": cs[8],
        "engine_torque_n_m": engine_prev["engine_state"][1] if engine_prev else float("nan"),
        "throttle": ctrl_prev["throttle_command"][0] if ctrl_prev else float("nan"),
        "half_shaft_torque_n_m": mount_out["vehicle_state"][6] if len(mount_out["vehicle_state"]) > 6 else float("nan"),
        "housing_moment_n_m": dl_prev["reaction_waveform"][-1],
    }
    for i, name in enumerate(("left", "right", "rear")):
        for k, ax in enumerate("xyz"):
            row[f"mount_{name}_f{ax}_n"] = mf[i, k]
    for k, ax in enumerate("xyz"):
        row[f"mount_total_f{ax}_n"] = tot[1 + k]
    for k, name in enumerate(("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")):
        row[f"powertrain_{name}"] = pt[1 + k]
    return row


def run_cosim(cfg: Config, progress=None, on_tick=None) -> SimResult:
    """Run all units tick by tick in this process.

    Parameters
    ----------
    cfg : Config
    progress : callable(fraction) or None
    on_tick : callable(tick, outputs: dict[unit, dict[port, ndarray]]) or None
        Sees every unit's outputs each tick (e.g. to compare with a ROS run).
    """
    units = build_units(cfg)
    prod = producers(units)
    states = {n: u.initial_state() for n, u in units.items()}
    current = {n: u.initial_outputs(states[n]) for n, u in units.items()}
    n_total = n_ticks(cfg)
    rows = []
    wall = 0.0
    prev = current
    for n in range(n_total):
        t0 = _time.perf_counter()
        new = {}
        for name, u in units.items():
            inputs = {p.name: current[prod[p.name]][p.name] for p in u.inputs}
            new[name] = u.step(states[name], inputs)
        wall += _time.perf_counter() - t0
        if on_tick is not None:
            on_tick(n, new)
        # mount outputs of tick n describe t_n; driveline outputs of tick n-1 describe t_n too
        rows.append(tick_rows(new["mount_vehicle"], current["driveline"], current["engine"] if n > 0 else None,
                              current["shift_controller"] if n > 0 else None))
        prev, current = current, new
        if progress is not None and n % max(1, n_total // 50) == 0:
            progress((n + 1) / n_total)
    del prev
    signals = stack_rows(rows)
    return SimResult(cfg.scenario.name, cfg.mount_mode, signals, wall_time_s=wall,
                     extra={"rejected_commands": int(states["driveline"].discrete.get("rejected", 0))})


def compare(a: SimResult, b: SimResult, keys=("jerk_m_s3", "vehicle_speed_m_s", "engine_speed_rad_s")) -> dict:
    """Max abs difference per signal (on the common time grid)."""
    n = min(len(a.time), len(b.time))
    return {k: float(np.max(np.abs(a.signals[k][:n] - b.signals[k][:n]))) for k in keys}
