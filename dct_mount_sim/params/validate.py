"""Physical-plausibility checks of a loaded Config (one-line ConfigError per problem).

The checks here read the parameters only. The checks that need the assembled model (inertia
tensor and mount stiffness positive definite, the RK4 step limit and the step plan) live in
:mod:`dct_mount_sim.solvers.stability` and run where a run is set up
(:func:`~dct_mount_sim.solvers.stability.load_run_config`, the solver, the co-simulation units).
"""

from __future__ import annotations

import dataclasses

from .loader import ConfigError
from .schema import EVEN_GEARS, MAX_CLUTCH_FORCE_N, MOUNT_NAMES, ODD_GEARS, TYRE_MODELS

MOUNT_REACH_M = 1.0
"""A mount point lies on the powertrain: every coordinate within 1 m of its centre of gravity
(assumption: a transverse engine and DCT span about 0.9 m x 0.7 m x 0.7 m; docs/model.md)."""
SLIP_CHECK_SPEED_M_PER_S = 50.0
"""Speed at which the slip tyre's relaxation rate v / sigma is checked against the RK4 step
(above the speed of every scenario)."""


def _positive(section, obj, names=None):
    for f in dataclasses.fields(obj):
        if names is not None and f.name not in names:
            continue
        v = getattr(obj, f.name)
        vals = v if isinstance(v, tuple) else (v,)
        for x in vals:
            if isinstance(x, (int, float)) and not x > 0:
                raise ConfigError(f"{section}.{f.name}: must be > 0, got {v}")


def validate(cfg) -> None:
    d = cfg.driveline
    _positive("driveline", d, [f.name for f in dataclasses.fields(d)
                               if f.name.startswith(("inertia_", "k"))])
    for name in ("c10_n_m_s_per_rad", "shaft_damping_ratio", "dmf_damping_n_m_s_per_rad"):
        if getattr(d, name) < 0:
            raise ConfigError(f"driveline.{name}: must be >= 0, got {getattr(d, name)}")
    if len(d.dmf_stage_stiffness_n_m_per_rad) != len(d.dmf_stage_angles_rad) + 1:
        raise ConfigError("driveline.dmf_stage_stiffness_n_m_per_rad: needs one more entry than dmf_stage_angles_rad")
    if list(d.dmf_stage_angles_rad) != sorted(d.dmf_stage_angles_rad) or min(d.dmf_stage_angles_rad) <= 0:
        raise ConfigError("driveline.dmf_stage_angles_rad: must be positive and increasing")
    _positive("driveline", d, ["dmf_stage_stiffness_n_m_per_rad"])
    c = cfg.clutch
    _positive("clutch", c)
    if c.outer_radius_m <= c.inner_radius_m:
        raise ConfigError("clutch.outer_radius_m: must exceed clutch.inner_radius_m")
    if c.mu_static < c.mu_kinetic:
        raise ConfigError("clutch.mu_static: must be >= clutch.mu_kinetic (static above kinetic)")
    g = cfg.gears
    _positive("gears", g, [f.name for f in dataclasses.fields(g)
                           if f.name not in ("helix_angle_rad", "mesh_harmonics")])
    if not 0.0 <= g.helix_angle_rad < 0.785398:
        raise ConfigError(f"gears.helix_angle_rad: must be in [0, 0.785398) (0 = spur gears), got {g.helix_angle_rad}")
    if g.mesh_harmonics < 0:
        raise ConfigError(f"gears.mesh_harmonics: must be >= 0 (0 = constant mean stiffness), got {g.mesh_harmonics}")
    if len(g.ratios) != 7 or len(g.pinion_teeth) != 7:
        raise ConfigError("gears.ratios: 7 forward gears expected (and 7 pinion_teeth)")
    if len(g.final_drive_pinion_teeth) != 2:
        raise ConfigError("gears.final_drive_pinion_teeth: two entries expected")
    e = cfg.engine
    _positive("engine", e, ["idle_speed_rpm", "reciprocating_mass_kg", "crank_radius_m"])
    if not 0 < e.rod_ratio < 0.5:
        raise ConfigError(f"engine.rod_ratio: must be in (0, 0.5), got {e.rod_ratio}")
    if not (len(e.harmonic_orders) == len(e.harmonic_amplitudes) == len(e.harmonic_phases_rad)):
        raise ConfigError("engine.harmonic_amplitudes: must match harmonic_orders and harmonic_phases_rad")
    nt, ns = len(e.map_throttle), len(e.map_speed_rpm)
    if len(e.map_torque_n_m) != nt or any(len(r) != ns for r in e.map_torque_n_m):
        raise ConfigError(f"engine.map_torque_n_m: must be {nt} rows x {ns} columns")
    for arr, nm in ((e.map_throttle, "map_throttle"), (e.map_speed_rpm, "map_speed_rpm")):
        if any(b <= a for a, b in zip(arr, arr[1:], strict=False)):
            raise ConfigError(f"engine.{nm}: must be strictly increasing")
    if e.map_throttle[0] != 0.0:
        # the first row is the closed-throttle (friction and pumping) torque: the gas-torque
        # harmonics scale with the indicated torque, the net torque minus this row
        raise ConfigError(f"engine.map_throttle: must start at 0 (the closed-throttle row), got {e.map_throttle[0]}")
    m = cfg.mount
    _positive("mount", m, ["mass_kg", "inertia_xx_kg_m2", "inertia_yy_kg_m2", "inertia_zz_kg_m2",
                           "stiffness_scale", "damping_scale"])
    if m.crank_axis not in ("x", "y"):
        raise ConfigError(f"mount.crank_axis: must be 'x' or 'y', got '{m.crank_axis}'")
    for name in MOUNT_NAMES:
        mp = getattr(m, name)
        for fld in ("position_m", "orientation_rad", "stiffness_n_per_m", "damping_n_s_per_m"):
            if len(getattr(mp, fld)) != 3:
                raise ConfigError(f"mount.{name}.{fld}: three values expected")
        if min(mp.stiffness_n_per_m) <= 0:
            raise ConfigError(f"mount.{name}.stiffness_n_per_m: must be > 0, got {list(mp.stiffness_n_per_m)}")
        if min(mp.damping_n_s_per_m) < 0:
            raise ConfigError(f"mount.{name}.damping_n_s_per_m: must be >= 0, got {list(mp.damping_n_s_per_m)}")
    for name in MOUNT_NAMES:
        pos = getattr(m, name).position_m
        if max(abs(x) for x in pos) > MOUNT_REACH_M:
            raise ConfigError(f"mount.{name}.position_m: each coordinate must lie within {MOUNT_REACH_M:g} m of the "
                              f"powertrain centre of gravity, got {list(pos)}")
    v = cfg.vehicle
    if v.tire_slip_damping_n_m_s_per_rad < 0:
        raise ConfigError("vehicle.tire_slip_damping_n_m_s_per_rad: must be >= 0, got "
                          f"{v.tire_slip_damping_n_m_s_per_rad}")
    _positive("vehicle", v, ["body_mass_kg", "wheel_radius_m", "wheel_inertia_kg_m2", "frontal_area_m2",
                             "air_density_kg_per_m3", "rolling_smoothing_speed_m_per_s", "gravity_m_per_s2",
                             "tyre_slip_stiffness_n", "tyre_relaxation_length_m", "tyre_slip_min_speed_m_per_s"])
    if not 0.0 < v.driven_wheel_inertia_fraction <= 1.0:
        raise ConfigError("vehicle.driven_wheel_inertia_fraction: must be in (0, 1], got "
                          f"{v.driven_wheel_inertia_fraction}")
    if v.tyre_model not in TYRE_MODELS:
        raise ConfigError(f"vehicle.tyre_model: expected one of {', '.join(TYRE_MODELS)}, got '{v.tyre_model}'")
    s, co = cfg.solver, cfg.cosim
    _positive("solver", s)
    _positive("cosim", co)
    # the step plan (RK4 limit, whole sub-steps, waveform samples) and the mount layout need the
    # assembled model: solvers.stability.check_model, called where a run is set up. The slip
    # tyre's relaxation rate needs only these parameters:
    for key, step in (("solver.step_s", s.step_s), ("cosim.substep_s", co.substep_s)):
        if v.tyre_model == "slip" and step > 2.5 * v.tyre_relaxation_length_m / SLIP_CHECK_SPEED_M_PER_S:
            raise ConfigError(f"vehicle.tyre_relaxation_length_m: {v.tyre_relaxation_length_m:g} m makes the tyre slip "
                              f"relax at {SLIP_CHECK_SPEED_M_PER_S:g} m/s faster than {key} = {step:g} s can follow "
                              f"with RK4 (needs >= {SLIP_CHECK_SPEED_M_PER_S * step / 2.5:.3g} m)")
    sc = cfg.scenario
    if not sc.duration_s > 0:
        raise ConfigError(f"scenario.duration_s: must be > 0, got {sc.duration_s}")
    for name, t0, _t1 in sc.events:
        if t0 < 0:
            raise ConfigError(f"events.{name}: window starts before 0 s")
    ic = sc.initial
    if ic.kind not in ("rest", "steady"):
        raise ConfigError(f"initial.kind: expected 'rest' or 'steady', got '{ic.kind}'")
    if ic.odd_gear not in ODD_GEARS:
        raise ConfigError(f"initial.odd_gear: must be one of {ODD_GEARS}, got {ic.odd_gear}")
    if ic.even_gear not in EVEN_GEARS:
        raise ConfigError(f"initial.even_gear: must be one of {EVEN_GEARS}, got {ic.even_gear}")
    if ic.kind == "steady" and ic.active_clutch not in (1, 2):
        raise ConfigError(f"initial.active_clutch: must be 1 or 2 for a steady start, got {ic.active_clutch}")
    ct = sc.controller
    for f in dataclasses.fields(ct):
        v = getattr(ct, f.name)
        if f.name.endswith("_force_n") and not 0 <= v <= MAX_CLUTCH_FORCE_N:
            raise ConfigError(f"controller.{f.name}: must be in 0..{MAX_CLUTCH_FORCE_N:g} N, got {v:g}")
    for name in ("launch_throttle_feedforward", "tip_throttle_high"):
        v = getattr(ct, name)
        if not 0 <= v <= 1:
            raise ConfigError(f"controller.{name}: must be in 0..1 (throttle fraction), got {v:g}")
    for i, point in enumerate(sc.driver.pedal):
        if len(point) != 2:
            raise ConfigError(f"driver.pedal[{i}]: expected [time_s, pedal], got {list(point)}")
        if not 0 <= point[1] <= 1:
            raise ConfigError(f"driver.pedal[{i}]: pedal must be in 0..1, got {point[1]:g}")
    times = [p[0] for p in sc.driver.pedal]
    if any(b < a for a, b in zip(times, times[1:], strict=False)):
        raise ConfigError("driver.pedal: times must not decrease")
    _check_name(sc.name)


MAX_NAME_CHARS = 100
"""Longest scenario name: it becomes part of file names (run folder, default bag folder)."""


def _check_name(name: str) -> None:
    """A scenario name names folders: no path separator, no control character, bounded length."""
    if not name or len(name) > MAX_NAME_CHARS:
        raise ConfigError(f"scenario.name: must be 1..{MAX_NAME_CHARS} characters, got {len(name)}")
    bad = [c for c in name if c in "/\\" or ord(c) < 32 or ord(c) == 127]
    if bad or name in (".", ".."):
        raise ConfigError(f"scenario.name: must not contain '/', '\\' or control characters and not be "
                          f"'.' or '..', got {name[:40]!r}")
