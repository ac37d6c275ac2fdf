"""In-process co-simulation runner: the units of :mod:`.units`, the Jacobi tick rule, no ROS.

This is the reference the ROS node set must reproduce bit for bit: same units, same inputs
per tick (each input port reads the value its producer emitted in the previous tick).
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..params import Config
from ..results import ResultStream, SignalRecorder, SimResult, stack_rows
from ..signals import AXES, signal_row
from .ports import JOINT_NAMES, MOUNT_NAMES
from .topology import initial_outputs, jacobi_tick, producers
from .unit import PortSpec
from .units import build_units, n_ticks


def _spec(port: str) -> PortSpec:
    """Declared port (W = 1: the rows below read no waveform by offset)."""
    return PortSpec.declared(port, 1)


_VS, _MF, _MT, _PT = (_spec(p) for p in ("vehicle_state", "mount_forces", "mount_total", "powertrain_state"))
_JS, _CS, _ES = _spec("joint_states"), _spec("clutch_states"), _spec("engine_state")
_MOUNT_FIELDS = tuple(tuple(f"{name}_{ax}" for ax in AXES) for name in MOUNT_NAMES)
_TOTAL_FIELDS = tuple(f"force_{ax}" for ax in AXES)
_PT_FIELDS = ("x", "y", "z", "roll", "pitch", "yaw")
_CRANK, _DRUM, _DISC1, _DISC2 = (JOINT_NAMES.index(n) for n in ("crank", "clutch_drum", "clutch1_disc", "clutch2_disc"))


def tick_rows(mount_out: dict, dl_prev: dict, engine_prev: dict, ctrl_prev: dict) -> dict:
    """One result row at t_n from the mount outputs of tick n and the driveline outputs of tick
    n-1 (both describe t_n), laid out by :func:`dct_mount_sim.signals.signal_row`."""
    vs = mount_out["vehicle_state"]
    mf = mount_out["mount_forces"]
    tot = mount_out["mount_total"]
    pt = mount_out["powertrain_state"]
    speed = _JS.get(dl_prev["joint_states"], "speed")
    cs = dl_prev["clutch_states"]
    return signal_row(
        [[_MF.get(mf, f) for f in fields] for fields in _MOUNT_FIELDS],
        [_MT.get(tot, f) for f in _TOTAL_FIELDS],
        [_PT.get(pt, f) for f in _PT_FIELDS],
        time_s=_VS.get(vs, "t"), vehicle_position_m=_VS.get(vs, "position"),
        vehicle_speed_m_s=_VS.get(vs, "speed"), vehicle_accel_m_s2=_VS.get(vs, "accel"),
        jerk_m_s3=_VS.get(vs, "jerk"), engine_speed_rad_s=speed[_CRANK], clutch_drum_speed_rad_s=speed[_DRUM],
        clutch1_disc_speed_rad_s=speed[_DISC1], clutch2_disc_speed_rad_s=speed[_DISC2],
        clutch1_torque_n_m=_CS.get(cs, "clutch1_torque"), clutch2_torque_n_m=_CS.get(cs, "clutch2_torque"),
        clutch1_locked=_CS.get(cs, "clutch1_locked"), clutch2_locked=_CS.get(cs, "clutch2_locked"),
        engine_torque_n_m=_ES.get(engine_prev["engine_state"], "torque") if engine_prev else float("nan"),
        throttle=ctrl_prev["throttle_command"][0] if ctrl_prev else float("nan"),
        half_shaft_torque_n_m=_VS.get(vs, "half_shaft_torque"),
        housing_moment_n_m=dl_prev["reaction_waveform"][-1])  # last sample of the last field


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
    current = initial_outputs(units, states)
    n_total = n_ticks(cfg)
    signals = SignalRecorder(n_total)
    rows = []  # at most one block (ResultStream.BLOCK_ROWS), then handed to the recorder
    wall = 0.0
    try:
        for n in range(n_total):
            t0 = _time.perf_counter()
            new = jacobi_tick(units, states, current, prod)
            wall += _time.perf_counter() - t0
            if on_tick is not None:
                on_tick(n, new)
            # mount outputs of tick n describe t_n; driveline outputs of tick n-1 describe t_n too
            rows.append(tick_rows(new["mount_vehicle"], current["driveline"], current["engine"] if n > 0 else None,
                                  current["shift_controller"] if n > 0 else None))
            if len(rows) == ResultStream.BLOCK_ROWS:
                signals.add_block(stack_rows(rows))
                rows = []
            current = new
            if progress is not None and n % max(1, n_total // 50) == 0:
                progress((n + 1) / n_total)
        if rows:
            signals.add_block(stack_rows(rows))
    except BaseException:
        signals.discard()
        raise
    return SimResult(cfg.scenario.name, cfg.mount_mode, signals.signals(), wall_time_s=wall,
                     extra={"rejected_commands": int(states["driveline"].discrete.get("rejected", 0))})


def compare(a: SimResult, b: SimResult, keys=("jerk_m_s3", "vehicle_speed_m_s", "engine_speed_rad_s")) -> dict:
    """Max abs difference per signal (on the common time grid)."""
    n = min(len(a.time), len(b.time))
    return {k: float(np.max(np.abs(a.signals[k][:n] - b.signals[k][:n]))) for k in keys}
