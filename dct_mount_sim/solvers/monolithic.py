"""Monolithic reference solver: the whole coupled model in one RK4 loop, one process.

The controller runs once per communication step ``h_comm_s`` with the same command timing
the co-simulation has (docs/cosim.md): clutch and gear commands computed at ``t_n`` act from
``t_{n+1}``, throttle from ``t_{n+2}``; the controller sees the wheel speed and pedal of
``t_{n-1}``. Within a step the integrator takes ``n_sub = h_comm / step_s`` RK4 steps.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..control.factory import initial_clutch_forces, make_controller, make_driver
from ..control.shift_controller import Commands, Measurements
from ..params import Config
from ..physics.driveline import D_C10, D_K10, M_LOCK1, M_LOCK2, preselect_gears
from ..physics.gears import gear_slot
from ..physics.steady import initial_state
from ..physics.vehicle import S_OMW, V_RW, mount_forces_series
from ..plant import Plant
from ..results import ResultStream, SignalRecorder, SimResult
from ..signals import signal_row
from .kernels import NX, WHEEL_LEN, advance_driveline, advance_monolithic, advance_mount, torque_wave_len
from .stability import check_model


class SimulationError(RuntimeError):
    """The run went non-finite; the message names the time and the subsystem."""


def wheel_speed(x, cfg: Config) -> float:
    """Wheel speed [rad/s] of the monolithic state ``x``: the slip tyre's wheel state, or the rigid
    tyre's ``V_v / r_w``."""
    if cfg.vehicle.tyre_model == "slip":
        return float(x[30 + S_OMW])
    return x[43] / cfg.vehicle.wheel_radius_m


def kernel_args(plant: Plant):
    dd, mv = plant.driveline, plant.mount
    return ((plant.engine_p, plant.map_throttle, plant.map_speed, plant.map_torque),
            (dd.dp, dd.springs, dd.stage_angles, dd.stage_stiffness, dd.inertia, dd.sign,
             dd.gear_table, dd.fd_table),
            (mv.vp, mv.minv, mv.stiffness, mv.damping, mv.e_crank, mv.e_cyl, mv.arm))


def _block_name(x):
    if not np.all(np.isfinite(x[:30])):
        return "driveline"
    if not np.all(np.isfinite(x[30:])):
        return "mount_vehicle"
    return None


def _isolated_origin(x_start, mode_start, n_sub, h, args):
    """The block that goes non-finite (or grows by orders of magnitude more than the other) on its
    own over the failed step, the other block's coupling
    held at its start value (driveline: wheel and housing still, engine torque 0; mount/body: hub
    still, housing moment and shaking force 0), or None when both or neither do. The frame term
    hands the housing's acceleration to every rotor within a stage, so in the coupled replay both
    blocks fail in the same step."""
    thr, fn1, fn2, s1, s2, eargs, dargs, margs = args
    n_w = 2
    # a small perturbation, so that an unstable block at an equilibrium leaves it on its own
    xd = x_start[:30] + 1e-9
    wheel = np.zeros(WHEEL_LEN)
    ok_d = advance_driveline(xd, n_sub, h, n_sub * h, np.zeros(torque_wave_len(n_w)), n_w, wheel, fn1, fn2, s1, s2,
                             mode_start.copy(), *dargs, float(margs[0][V_RW]), np.zeros(4 * n_w), np.zeros(9))
    wave = np.zeros(4 * n_w)
    wave[:n_w] = x_start[14]
    wave[n_w:2 * n_w] = x_start[29]
    xm = x_start[30:] + 1e-9
    ok_m = advance_mount(xm, n_sub, h, n_sub * h, wave, np.zeros(n_w), n_w, dargs[0][D_K10], dargs[0][D_C10], *margs,
                         np.zeros(4))
    if ok_d != ok_m:
        return "mount_vehicle" if ok_d else "driveline"
    if not ok_d:
        return None
    # both finite (an unstable block may take more than one step to overflow): the one that grew
    # by orders of magnitude more, relative to its start
    g_d = np.max(np.abs(xd)) / (np.max(np.abs(x_start[:30])) + 1.0)
    g_m = np.max(np.abs(xm)) / (np.max(np.abs(x_start[30:])) + 1.0)
    if max(g_d, g_m) > 1e3 * min(g_d, g_m):
        return "mount_vehicle" if g_m > g_d else "driveline"
    return None


def _locate_nonfinite(x_start, mode_start, n_sub, h, args, t0):
    """Replay a failed communication step one RK4 step at a time; return the time the state
    first went non-finite and the subsystem it started in (the blocks contaminate each other
    within one step, so the origin is the block that had grown most, relative to its size,
    in the last finite step)."""
    x = x_start.copy()
    mode = mode_start.copy()
    out = np.zeros(10)
    thr, fn1, fn2, s1, s2, eargs, dargs, margs = args
    x_prev = x.copy()
    for k in range(n_sub):
        x_prev[:] = x
        advance_monolithic(x, 1, h, thr, fn1, fn2, s1, s2, mode, *eargs, *dargs, *margs, out)
        if _block_name(x) is not None:
            alone = _isolated_origin(x_start, mode_start, n_sub, h, args)
            if alone is not None:
                return t0 + (k + 1) * h, alone
            growth = [np.max(np.abs(x_prev[sl]) / (np.abs(x_start[sl]) + 1.0)) for sl in (slice(0, 30), slice(30, NX))]
            return t0 + (k + 1) * h, ("driveline", "mount_vehicle")[int(np.argmax(growth))]
    return t0 + n_sub * h, _block_name(x) or "driveline"


# layout of one recorded sample: time, the state x (NX), the kernel outputs (10), lock flags, throttle
_R_T, _R_X, _R_OUT, _R_LOCK, _R_THR = 0, 1, 1 + NX, 1 + NX + 10, 1 + NX + 12
_R_WIDTH = _R_THR + 1


def record_sample(rec, i, t, x, mode, out, throttle) -> None:
    """Store sample ``i`` of the raw outputs in ``rec`` (n, _R_WIDTH); :func:`signals_from_records`
    turns them into signals after the run (no per-sample dict)."""
    r = rec[i]
    r[_R_T] = t
    r[_R_X:_R_X + NX] = x
    r[_R_OUT:_R_OUT + 10] = out
    r[_R_LOCK] = mode[M_LOCK1]
    r[_R_LOCK + 1] = mode[M_LOCK2]
    r[_R_THR] = throttle


def signals_from_records(rec, plant: Plant) -> dict:
    """Signals (dict keyed as ``results.COLUMNS``, arrays (n,)) from the raw samples ``rec``, laid
    out by :func:`dct_mount_sim.signals.signal_row` (the mapper the co-simulation uses too)."""
    x = rec[:, _R_X:_R_X + NX]
    out = rec[:, _R_OUT:_R_OUT + 10]
    xm = x[:, 30:NX]
    forces, total = mount_forces_series(xm, out[:, 0], out[:, 2], out[:, 6], plant.mount)
    sig = signal_row(
        forces.transpose(1, 2, 0), total[:, :3].T, xm[:, :6].T,
        time_s=rec[:, _R_T], vehicle_position_m=xm[:, 12], vehicle_speed_m_s=xm[:, 13],
        vehicle_accel_m_s2=out[:, 0], jerk_m_s3=out[:, 8], engine_speed_rad_s=x[:, 15],
        clutch_drum_speed_rad_s=x[:, 18], clutch1_disc_speed_rad_s=x[:, 19],
        clutch2_disc_speed_rad_s=x[:, 23], clutch1_torque_n_m=out[:, 3], clutch2_torque_n_m=out[:, 4],
        clutch1_locked=rec[:, _R_LOCK], clutch2_locked=rec[:, _R_LOCK + 1], engine_torque_n_m=out[:, 5],
        throttle=rec[:, _R_THR], half_shaft_torque_n_m=out[:, 1], housing_moment_n_m=out[:, 2])
    return {k: np.array(v, dtype=float) for k, v in sig.items()}


def run_monolithic(cfg: Config, progress=None) -> SimResult:
    """Integrate ``cfg.scenario`` and return the sampled signals.

    Parameters
    ----------
    cfg : Config
    progress : callable(fraction: float) or None
        Called about 50 times during the run.
    """
    check_model(cfg)  # ConfigError for a model no solver step can run (before Plant: K may be singular)
    plant = Plant(cfg)
    dd = plant.driveline
    init = initial_state(cfg, dd)
    x = np.concatenate([init.theta, init.omega, init.xm])
    assert x.shape == (NX,)
    mode = init.mode.copy()
    slots = init.slots.copy()
    ctrl = make_controller(cfg, init)
    pedal = make_driver(cfg)
    h_comm = cfg.cosim.h_comm_s
    h = cfg.solver.step_s
    n_sub = int(round(h_comm / h))
    n_ticks = int(round(cfg.scenario.duration_s / h_comm))
    every = max(1, int(round(1.0 / (cfg.solver.output_rate_hz * h_comm))))
    eargs, dargs, margs = kernel_args(plant)
    out = np.zeros(10)
    # command pipeline (see module docstring)
    pending_clutch = Commands((0.0, 0.0), init.gears, init.throttle)
    applied = Commands((0.0, 0.0), init.gears, init.throttle)
    if cfg.scenario.initial.kind == "steady":
        pending_clutch = applied = Commands(initial_clutch_forces(cfg), init.gears, init.throttle)
    throttle_queue = [init.throttle, init.throttle]
    prev_wheel = wheel_speed(x, cfg)
    prev_pedal = pedal(0.0)
    # compile (cached) outside the timed loop
    t_c = _time.perf_counter()
    advance_monolithic(x.copy(), 0, h, init.throttle, 0.0, 0.0, slots[0], slots[1], mode.copy(), *eargs, *dargs,
                       *margs, out)
    compile_s = _time.perf_counter() - t_c
    # initial sample (outputs at t = 0)
    advance_monolithic(x, 0, h, init.throttle, applied.clutch_force_n[0], applied.clutch_force_n[1],
                       slots[0], slots[1], mode, *eargs, *dargs, *margs, out)
    # raw samples in blocks, turned into signals block by block (memory independent of the duration)
    signals = SignalRecorder(1 + n_ticks // every)
    rec = np.empty((min(signals.n_rows, ResultStream.BLOCK_ROWS), _R_WIDTH))
    n_rec = 0
    record_sample(rec, n_rec, 0.0, x, mode, out, init.throttle)
    n_rec += 1
    try:
        wall = 0.0
        for n in range(n_ticks):
            t_n = n * h_comm
            meas = Measurements(float(x[15]), (mode[M_LOCK1] > 0.5, mode[M_LOCK2] > 0.5),
                                (float(x[19]), float(x[23])), prev_wheel, prev_pedal)
            cmd = ctrl.update(t_n, meas)
            prev_wheel = wheel_speed(x, cfg)
            prev_pedal = pedal(t_n)
            applied, pending_clutch = pending_clutch, cmd
            throttle_queue.append(cmd.throttle)
            thr = throttle_queue.pop(0)
            preselect_gears(x, mode, slots, (gear_slot(0, applied.gears[0]), gear_slot(1, applied.gears[1])),
                            applied.clutch_force_n, dd.gear_table)
            x_start, mode_start = x.copy(), mode.copy()
            t0 = _time.perf_counter()
            ok = advance_monolithic(x, n_sub, h, thr, applied.clutch_force_n[0], applied.clutch_force_n[1],
                                    slots[0], slots[1], mode, *eargs, *dargs, *margs, out)
            wall += _time.perf_counter() - t0
            if not ok:
                t_bad, name = _locate_nonfinite(x_start, mode_start, n_sub, h, (
                    thr, applied.clutch_force_n[0], applied.clutch_force_n[1], slots[0], slots[1], eargs, dargs, margs),
                    t_n)
                raise SimulationError(f"state became non-finite at t = {t_bad:.5f} s in subsystem '{name}' "
                                      "(try a smaller solver.step_s)")
            if (n + 1) % every == 0:
                if n_rec == len(rec):
                    signals.add_block(signals_from_records(rec, plant))
                    n_rec = 0
                record_sample(rec, n_rec, (n + 1) * h_comm, x, mode, out, thr)
                n_rec += 1
            if progress is not None and n % max(1, n_ticks // 50) == 0:
                progress((n + 1) / n_ticks)
        if progress is not None:
            progress(1.0)
    except BaseException:
        signals.discard()
        raise
    signals.add_block(signals_from_records(rec[:n_rec], plant))
    return SimResult(cfg.scenario.name, cfg.mount_mode, signals.signals(), wall_time_s=wall,
                     compile_time_s=compile_s)
