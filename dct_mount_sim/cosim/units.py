"""The co-simulation units: engine, driveline, mount_vehicle, shift_controller, driver.

Each unit wraps the same physics / controller code the monolithic solver uses. Port names are
unique across producers, so the wiring is implicit: an input port reads the output port of
the same name. Window bookkeeping (docs/cosim.md), tick ``n``, ``t_n = n H``:

* driveline integrates window ``[t_n, t_{n+1}]`` and emits its state at ``t_{n+1}`` plus the
  reaction waveform of that window;
* mount_vehicle integrates the previous window ``[t_{n-1}, t_n]`` with that waveform (one tick
  behind, so its inputs are interpolated, not extrapolated) and emits the state at ``t_n``;
* engine emits the torque waveform of window ``n+1`` (driveline's next) and the shaking force
  of window ``n`` (mount's next), from the crank state of ``t_n`` predicted forward;
* shift_controller emits commands that the driveline applies from ``t_{n+1}``; the engine
  turns the throttle into torque from ``t_{n+2}``.
Every state-carrying port begins with the simulation time the values belong to.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.factory import initial_clutch_forces, make_controller, make_driver
from ..control.shift_controller import Measurements
from ..params import Config
from ..params.schema import MAX_CLUTCH_FORCE_N
from ..physics.clutch import static_capacity
from ..physics.driveline import D_C10, D_CL_N, D_CL_R, D_K10, D_MU_S, M_LOCK1, M_LOCK2, preselect_gears
from ..physics.engine import mean_torque
from ..physics.gears import EVEN_GEARS, ODD_GEARS, gear_slot
from ..physics.steady import initial_state
from ..physics.vehicle import N_MOUNT_STATES, S_OMW, S_THW, mount_forces, mount_vehicle_deriv, road_load
from ..plant import Plant
from ..solvers.kernels import (
    NX,
    advance_driveline,
    advance_mount,
    driveline_rhs,
    engine_torque_wave,
    engine_waveform,
    full_rhs,
    torque_wave_len,
)
from ..solvers.monolithic import kernel_args
from ..solvers.stability import check_model
from .frame import wheel_relative
from .unit import PortSpec, Unit, UnitState

WHEEL_STATE_DOC = ("t [s], wheel angle [rad], speed [rad/s], accel [rad/s^2], housing rotation about the crank "
                   "axis [rad], its rate [rad/s] and acceleration [rad/s^2]")


REJECT_REASONS = ("throttle_nonfinite", "throttle_out_of_range", "clutch_force_nonfinite",
                  "clutch_force_out_of_range", "gear_nonfinite", "gear_invalid")
"""Why a command value was replaced: NaN/inf -> 0 (throttle, force) or the current gear; a
throttle outside 0..1 or a force outside 0..MAX_CLUTCH_FORCE_N -> clamped; a gear that is not
an integer of the shaft's table -> the current gear. Each value counts once."""


def count_rejected(state: UnitState, reason: str) -> None:
    """Count one replaced command value: ``discrete["rejected"]`` (total) and
    ``discrete["rejected_by"][reason]``."""
    state.discrete["rejected"] = state.discrete.get("rejected", 0) + 1
    by = state.discrete.setdefault("rejected_by", {})
    by[reason] = by.get(reason, 0) + 1


class CosimError(RuntimeError):
    """A unit's state went non-finite; the message names the time and the unit."""


def _stamped(t: float, values: np.ndarray, more: np.ndarray | None = None) -> np.ndarray:
    """``[t, *values, *more]`` as one new float array (a port vector: time first); 1-D parts."""
    n = len(values)
    out = np.empty(1 + n + (0 if more is None else len(more)))
    out[0] = t
    out[1:1 + n] = values
    if more is not None:
        out[1 + n:] = more
    return out


def _initial_coupling(plant: Plant, init):
    """Values of the coupling signals at t = 0 from the shared initial state (one full RHS)."""
    x = np.concatenate([init.theta, init.omega, init.xm])
    eargs, dargs, margs = kernel_args(plant)
    f = list(initial_clutch_forces(plant.cfg))
    dx = np.zeros(NX)
    out = np.zeros(10)
    full_rhs(x, init.throttle, f[0], f[1], init.slots[0], init.slots[1], init.mode.copy(), *eargs, *dargs,
             *margs, np.zeros(15), np.zeros(6), dx, out)
    return x, dx, out, f


class _Base(Unit):
    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg.cosim.h_comm_s)
        self.cfg = cfg
        self.plant = plant or Plant(cfg)
        self.n_w = int(cfg.cosim.waveform_samples)
        self.n_sub = int(round(cfg.cosim.h_comm_s / cfg.cosim.substep_s))
        self.h = cfg.cosim.substep_s
        self.init = initial_state(cfg, self.plant.driveline)
        self.x0, self.dx0, self.out0, self.f0 = _initial_coupling(self.plant, self.init)

    def t(self, tick: int) -> float:
        return tick * self.h_comm_s


class EngineUnit(_Base):
    """Engine torque source (stateless): torque and shaking-force waveforms."""

    name = "engine"

    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg, plant)
        self.inputs = (PortSpec.declared("crank_state", self.n_w,
            "t [s], crank angle [rad], speed [rad/s], accel [rad/s^2]"),
                       PortSpec.declared("throttle_command", self.n_w, "throttle 0..1"))
        self.outputs = (
            PortSpec.declared("torque_waveform", self.n_w,
                "engine torque [N m] at W instants over the driveline's next window on the predicted "
                "crank motion, its speed and angle derivatives, and the prediction's reference"),
            PortSpec.declared("shaking_waveform", self.n_w,
                "shaking force along the cylinder axis [N] over the mount's next window"),
            PortSpec.declared("engine_state", self.n_w, "t [s], torque [N m], mean torque [N m], speed [rad/s]"),
        )

    def initial_state(self) -> UnitState:
        return UnitState(np.zeros(0))

    def _emit(self, tick: int, crank: np.ndarray, throttle: float):
        W = self.n_w
        p = self.plant
        torque = np.empty(torque_wave_len(W))
        shake = np.empty(W)
        dummy = np.empty(W)
        t_c = crank[0]
        # linear crank prediction: the crank acceleration is dominated by the engine orders
        # (thousands of rad/s^2 at 50-200 Hz), so extrapolating with it over 1-2 ms does harm.
        # The torque goes out with its speed and angle derivatives: the driveline corrects it to
        # its own crank motion (the held speed alone biases the mean torque, docs/cosim.md)
        pred = np.array([crank[1], crank[2], 0.0])
        engine_torque_wave(self.t(tick + 1) - t_c, W, self.h_comm_s, pred, throttle, p.engine_p,
                           p.map_throttle, p.map_speed, p.map_torque, torque)
        engine_waveform(self.t(tick) - t_c, W, self.h_comm_s, pred, throttle, p.engine_p,
                        p.map_throttle, p.map_speed, p.map_torque, dummy, shake)
        tm = mean_torque(throttle, crank[2], p.map_throttle, p.map_speed, p.map_torque)
        return {"torque_waveform": torque, "shaking_waveform": shake,
                "engine_state": np.array([self.t(tick + 1), torque[0], tm, crank[2]])}

    def initial_outputs(self, state: UnitState):
        crank = np.array([0.0, self.x0[0], self.x0[15], self.dx0[15]])
        return self._emit(-1, crank, self.init.throttle)

    def step(self, state: UnitState, inputs):
        thr = float(inputs["throttle_command"][0])
        if not math.isfinite(thr):
            thr = 0.0
            count_rejected(state, "throttle_nonfinite")
        elif thr < 0.0 or thr > 1.0:
            thr = min(1.0, max(0.0, thr))
            count_rejected(state, "throttle_out_of_range")
        out = self._emit(state.tick, inputs["crank_state"], thr)
        state.tick += 1
        return out


class DrivelineUnit(_Base):
    """Crank through DMF, both clutches, gears, final drives, differential and half shaft."""

    name = "driveline"

    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg, plant)
        mv = self.plant.mount
        rigid = cfg.mount_mode == "rigid"
        self.g_housing = 0.0 if rigid else float(mv.e_crank @ mv.minv[3:, 3:] @ mv.e_crank)
        self.inputs = (
            PortSpec.declared("torque_waveform", self.n_w,
                "engine torque [N m] over this window and its linearisation"),
            PortSpec.declared("clutch_command", self.n_w, "normal force clutch 1, clutch 2 [N]"),
            PortSpec.declared("gear_command", self.n_w,
                "gear to hold on the odd shaft (0,1,3,5,7) and even shaft (0,2,4,6,-1)"),
            PortSpec.declared("wheel_state", self.n_w, WHEEL_STATE_DOC),
        )
        self.outputs = (
            PortSpec.declared("crank_state", self.n_w, "t [s], crank angle [rad], speed [rad/s], accel [rad/s^2]"),
            PortSpec.declared("reaction_waveform", self.n_w,
                "hub angle [rad], speed [rad/s], acceleration [rad/s^2] and "
                     "housing moment [N m] at W instants over the window just integrated"),
            PortSpec.declared("joint_states", self.n_w,
                "t [s], 15 angles [rad], 15 speeds [rad/s], 15 accelerations [rad/s^2]"),
            PortSpec.declared("clutch_states", self.n_w, "t [s], per clutch: slip [rad/s], torque [N m], locked 0/1, "
                     "static capacity [N m], normal force [N]; then the clutch drum speed [rad/s]"),
            PortSpec.declared("gear_state", self.n_w, "t [s], gear engaged on the odd and even shafts"),
        )
        self._wheel_port = self.inputs[3]
        fields = [self._wheel_port.index(f) for f in
                  ("t", "angle", "speed", "accel", "housing_angle", "housing_rate", "housing_accel")]
        if fields != list(range(7)):  # the port is handed to the frame kernel as it is
            raise ValueError(f"wheel_state: fields at {fields}, the frame kernel reads them at 0..6")
        self._moment_slice = self.outputs[1].slice("housing_moment")
        self._no_wave = np.zeros(4 * self.n_w)
        dp = self.plant.driveline.dp
        self._clutch_geometry = (float(dp[D_CL_N]), float(dp[D_CL_R]), float(dp[D_MU_S]))

    def initial_state(self) -> UnitState:
        return UnitState(self.x0[:30].copy(), {"mode": self.init.mode.copy(), "slots": self.init.slots.copy(),
                                               "rejected": 0, "fn": list(self.f0)})

    def _outputs(self, tick_end: int, state: UnitState, wave, fn, t_c):
        x = state.x
        mode = state.discrete["mode"]
        slots = state.discrete["slots"]
        t_end = self.t(tick_end)
        alpha = state.discrete["alpha"]
        n_s, r, mu = self._clutch_geometry
        cap = [static_capacity(f, n_s, r, mu) for f in fn]
        w_drum, w_1, w_2 = float(x[18]), float(x[19]), float(x[23])  # Python floats: same IEEE arithmetic
        clutch = np.array([t_end,
                           w_drum - w_1, t_c[0], mode[M_LOCK1], cap[0], fn[0],
                           w_drum - w_2, t_c[1], mode[M_LOCK2], cap[1], fn[1], w_drum])
        gears = np.array([t_end, ODD_GEARS[slots[0]], EVEN_GEARS[slots[1]]], dtype=float)
        return {"crank_state": np.array([t_end, x[0], x[15], alpha[0]]), "reaction_waveform": wave,
                "joint_states": _stamped(t_end, x[:30], alpha), "clutch_states": clutch, "gear_state": gears}

    def initial_outputs(self, state: UnitState):
        state.discrete["alpha"] = self.dx0[15:30].copy()
        W = self.n_w
        wave = np.concatenate([np.full(W, self.x0[14]), np.full(W, self.x0[29]), np.full(W, self.dx0[29]),
                               np.full(W, self.out0[2])])
        return self._outputs(0, state, wave, self.f0, (self.out0[3], self.out0[4]))

    def _commands(self, state, inputs):
        fn = []
        for f in inputs["clutch_command"]:
            if not math.isfinite(f):
                count_rejected(state, "clutch_force_nonfinite")
                f = 0.0
            elif f < 0.0 or f > MAX_CLUTCH_FORCE_N:
                count_rejected(state, "clutch_force_out_of_range")
                f = min(MAX_CLUTCH_FORCE_N, max(0.0, f))
            fn.append(float(f))
        want = []
        for path, g in enumerate(inputs["gear_command"]):
            table = ODD_GEARS if path == 0 else EVEN_GEARS
            cur = table[state.discrete["slots"][path]]
            if not math.isfinite(g):
                count_rejected(state, "gear_nonfinite")
                g = cur
            elif int(g) != g or int(g) not in table:
                count_rejected(state, "gear_invalid")
                g = cur
            want.append(int(g))
        return fn, want

    def step(self, state: UnitState, inputs):
        n = state.tick
        fn, want = self._commands(state, inputs)
        mode = state.discrete["mode"]
        slots = state.discrete["slots"]
        x = state.x
        dd = self.plant.driveline
        preselect_gears(x, mode, slots, (gear_slot(0, want[0]), gear_slot(1, want[1])), fn, dd.gear_table)
        wheel = self._wheel_relative(state, inputs["wheel_state"], n)
        W = self.n_w
        wave = np.empty(4 * W)
        out = np.zeros(9)
        ok = advance_driveline(x, self.n_sub, self.h, self.h_comm_s, np.ascontiguousarray(inputs["torque_waveform"]),
                               W, wheel, fn[0], fn[1], slots[0], slots[1], mode, dd.dp, dd.springs, dd.stage_angles,
                               dd.stage_stiffness, dd.inertia, dd.sign, dd.gear_table, dd.fd_table,
                               self.cfg.vehicle.wheel_radius_m, wave, out)
        if not ok:
            raise CosimError(f"state became non-finite at t = {self.t(n + 1):.4f} s in unit 'driveline'")
        # accelerations at the window end (for the crank extrapolation and joint_states)
        dx = np.zeros(30)
        wheel_end = wheel.copy()
        wheel_end[0] += self.h_comm_s
        tmp = np.zeros(9)
        driveline_rhs(x, self.h_comm_s, np.ascontiguousarray(inputs["torque_waveform"]), W, self.h_comm_s,
                      wheel_end, fn[0], fn[1], slots[0], slots[1], mode, dd.dp, dd.springs, dd.stage_angles,
                      dd.stage_stiffness, dd.inertia, dd.sign, dd.gear_table, dd.fd_table,
                      self.cfg.vehicle.wheel_radius_m, np.zeros(15), dx, tmp)
        state.discrete["alpha"] = dx[15:30].copy()
        state.discrete["last_wave"] = wave
        state.tick += 1
        return self._outputs(n + 1, state, wave, fn, (tmp[2], tmp[3]))

    def _wheel_relative(self, state, wi, n):
        """Wheel motion relative to the housing at ``t_n`` as (0, angle, speed, accel) for the kernel.

        The mount unit's state is one window old (``t_(n-1)``): wheel and housing rotation are
        extrapolated to ``t_n``, and the housing's inertial response to the change of this unit's
        own housing moment over ``[t_(n-1), t_n]`` (known from the last window's waveform) is
        added, ``d2(psi)/dt2 = g (M_h - M_h(t_(n-1)))`` with ``g = e^T J^-1 e``: the engine-order
        vibration of the housing is mass-controlled, and it is what the extrapolation cannot
        predict (docs/cosim.md)."""
        last = state.discrete.get("last_wave")
        hist = state.discrete.get("frame_rest")
        if hist is None:  # count, then r at t_(n-3) and t_(n-2): the parabola of the frame term
            hist = state.discrete["frame_rest"] = np.zeros(3)
        out = np.empty(9)
        wheel_relative(wi, self.t(n), self.h_comm_s,
                       self._no_wave if last is None else last, last is not None, self._moment_slice.start,
                       self.n_w, self.g_housing, hist, out)
        return out


class MountVehicleUnit(_Base):
    """Six-DOF powertrain on three mounts plus vehicle body and wheels (one window behind)."""

    name = "mount_vehicle"

    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg, plant)
        self.inputs = (PortSpec.declared("reaction_waveform", self.n_w, "see driveline"),
                       PortSpec.declared("shaking_waveform", self.n_w, "see engine"))
        self.outputs = (
            PortSpec.declared("wheel_state", self.n_w, WHEEL_STATE_DOC),
            PortSpec.declared("vehicle_state", self.n_w,
                "t [s], position [m], speed [m/s], accel [m/s^2], jerk [m/s^3], "
                     "road load [N], half-shaft torque [N m]"),
            PortSpec.declared("mount_forces", self.n_w,
                "t [s], force on the body of the left, right, rear mount (x, y, z) [N]"),
            PortSpec.declared("mount_total", self.n_w,
                "t [s], total force [N] and moment [N m] of the mounts on the body"),
            PortSpec.declared("powertrain_state", self.n_w,
                "t [s], powertrain displacement (6) [m, rad] and rates (6)"),
        )

        self._slip_tyre = cfg.vehicle.tyre_model == "slip"
        self._e_crank = tuple(float(v) for v in self.plant.mount.e_crank)

    def initial_state(self) -> UnitState:
        return UnitState(self.x0[30:NX].copy())

    def _outputs(self, tick: int, xm, a_v, jerk, m_h, f_s, t_hs):
        t = self.t(tick)
        rw = self.cfg.vehicle.wheel_radius_m
        mv = self.plant.mount
        forces, total = mount_forces(xm, a_v, m_h, f_s, mv)
        f_load, _ = road_load(xm[13], mv.vp)
        dxm = np.zeros(N_MOUNT_STATES)
        mount_vehicle_deriv(xm, t_hs, m_h, f_s, mv.vp, mv.minv, mv.stiffness, mv.damping, mv.e_crank, mv.e_cyl,
                            mv.arm, np.zeros(6), dxm)
        # the housing rotation about the crank axis e: the dot products as numpy's x @ e sums
        # three terms (left to right), on Python floats
        e0, e1, e2 = self._e_crank
        q, dq = xm.tolist(), dxm.tolist()
        x_v, v_v = q[12], q[13]
        if self._slip_tyre:  # the wheel's own states (docs/model.md, "Tyre")
            wheel = (xm[S_THW], xm[S_OMW], dxm[S_OMW])
        else:
            wheel = (x_v / rw, v_v / rw, a_v / rw)
        return {
            "wheel_state": np.array([t, *wheel, q[3] * e0 + q[4] * e1 + q[5] * e2,
                                     q[9] * e0 + q[10] * e1 + q[11] * e2, dq[9] * e0 + dq[10] * e1 + dq[11] * e2]),
            "vehicle_state": np.array([t, x_v, v_v, a_v, jerk, f_load, t_hs]),
            "mount_forces": _stamped(t, forces.ravel()),
            "mount_total": _stamped(t, total),
            "powertrain_state": _stamped(t, xm[:12]),
        }

    def initial_outputs(self, state: UnitState):
        return self._outputs(0, state.x, self.out0[0], self.out0[8] if len(self.out0) > 8 else 0.0,
                             self.out0[2], self.out0[6], self.out0[1])

    WARM_UP_STEPS = 2
    """Tick 0 only repeats the initial outputs; tick 1 is the first to call the mount kernel
    (loading it after the grant of tick 0 held the run up ~25 ms)."""

    def step(self, state: UnitState, inputs):
        n = state.tick
        state.tick += 1
        if n == 0:
            state.discrete["last"] = self.initial_outputs(state)
            return state.discrete["last"]
        mv = self.plant.mount
        out = np.zeros(4)
        rwave = np.ascontiguousarray(inputs["reaction_waveform"])
        swave = np.ascontiguousarray(inputs["shaking_waveform"])
        dd = self.plant.driveline
        ok = advance_mount(state.x, self.n_sub, self.h, self.h_comm_s, rwave, swave, self.n_w, dd.dp[D_K10],
                           dd.dp[D_C10], mv.vp, mv.minv,
                           mv.stiffness, mv.damping, mv.e_crank, mv.e_cyl, mv.arm, out)
        if not ok:
            raise CosimError(f"state became non-finite at t = {self.t(n):.4f} s in unit 'mount_vehicle'")
        return self._outputs(n, state.x, out[0], out[1], out[3], swave[-1], out[2])


class ShiftControllerUnit(_Base):
    """Launch control, shift schedule, clutch-to-clutch shifts, torque intervention."""

    name = "shift_controller"

    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg, plant)
        self.inputs = tuple(PortSpec.declared(p, self.n_w)
                            for p in ("crank_state", "clutch_states", "wheel_state", "driver_command"))
        self.outputs = (PortSpec.declared("clutch_command", self.n_w, "normal force clutch 1, clutch 2 [N]"),
                        PortSpec.declared("gear_command", self.n_w, "gear on the odd and even shafts"),
                        PortSpec.declared("throttle_command", self.n_w, "throttle 0..1"))
        self._in = {p.name: p for p in self.inputs}
        cs = self._in["clutch_states"]
        # the offsets of the fields read every tick
        self._i_drum, self._i_lock1, self._i_lock2, self._i_slip1, self._i_slip2 = (
            cs.index(f) for f in ("drum_speed", "clutch1_locked", "clutch2_locked", "clutch1_slip", "clutch2_slip"))
        self._i_crank = self._in["crank_state"].index("speed")
        self._i_wheel = self._in["wheel_state"].index("speed")
        self._i_pedal = self._in["driver_command"].index("pedal")

    def initial_state(self) -> UnitState:
        return UnitState(np.zeros(0), {"controller": make_controller(self.cfg, self.init)})

    def initial_outputs(self, state: UnitState):
        return {"clutch_command": np.array(self.f0, float), "gear_command": np.array(self.init.gears, float),
                "throttle_command": np.array([self.init.throttle])}

    def step(self, state: UnitState, inputs):
        n = state.tick
        c = inputs["clutch_states"]
        drum = float(c[self._i_drum])
        meas = Measurements(float(inputs["crank_state"][self._i_crank]),
                            (float(c[self._i_lock1]) > 0.5, float(c[self._i_lock2]) > 0.5),
                            (drum - float(c[self._i_slip1]), drum - float(c[self._i_slip2])),
                            float(inputs["wheel_state"][self._i_wheel]), float(inputs["driver_command"][self._i_pedal]))
        cmd = state.discrete["controller"].update(self.t(n), meas)
        state.tick += 1
        return {"clutch_command": np.array(cmd.clutch_force_n, float), "gear_command": np.array(cmd.gears, float),
                "throttle_command": np.array([cmd.throttle])}


class DriverUnit(_Base):
    """Scenario driver: pedal position from the scenario profile."""

    name = "driver"

    def __init__(self, cfg: Config, plant: Plant | None = None):
        super().__init__(cfg, plant)
        self.inputs = ()
        self.outputs = (PortSpec.declared("driver_command", self.n_w, "t [s], pedal 0..1"),)
        self.pedal = make_driver(cfg)

    def initial_state(self) -> UnitState:
        return UnitState(np.zeros(0))

    def initial_outputs(self, state: UnitState):
        return {"driver_command": np.array([0.0, self.pedal(0.0)])}

    def step(self, state: UnitState, inputs):
        n = state.tick
        state.tick += 1
        return {"driver_command": np.array([self.t(n), self.pedal(self.t(n))])}


UNIT_CLASSES = {c.name: c for c in (EngineUnit, DrivelineUnit, MountVehicleUnit, ShiftControllerUnit, DriverUnit)}


def build_units(cfg: Config, names=None) -> dict:
    """Instantiate the units (all, or those in ``names``) sharing one Plant."""
    check_model(cfg)  # ConfigError for a model no sub-step can run (before Plant: K may be singular)
    plant = Plant(cfg)
    names = list(UNIT_CLASSES) if names is None else list(names)
    for n in names:
        if n not in UNIT_CLASSES:
            raise KeyError(f"unknown unit '{n}' (known: {', '.join(UNIT_CLASSES)})")
    return {n: UNIT_CLASSES[n](cfg, plant) for n in names}


def n_ticks(cfg: Config) -> int:
    """Ticks a run takes: duration / H, plus one so the lagging mount unit reaches the end."""
    return int(round(cfg.scenario.duration_s / cfg.cosim.h_comm_s)) + 1
