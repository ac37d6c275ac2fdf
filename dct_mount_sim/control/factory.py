"""Build the scenario's controller and driver from a Config and its initial state."""

from __future__ import annotations

from ..params import Config
from ..physics.steady import InitialState
from .driver import PedalProfile
from .shift_controller import LaunchShiftController


def make_controller(cfg: Config, init: InitialState) -> LaunchShiftController:
    return LaunchShiftController(
        cfg.scenario.controller, cfg.engine.idle_speed_rpm, cfg.cosim.h_comm_s, init.gears,
        idle_throttle=init.idle_throttle, base_throttle=init.throttle,
        active_clutch=cfg.scenario.initial.active_clutch, firing_order=min(cfg.engine.harmonic_orders),
    )


def make_driver(cfg: Config) -> PedalProfile:
    return PedalProfile(cfg.scenario.driver)


def initial_clutch_forces(cfg: Config) -> tuple[float, float]:
    """Clutch normal forces [N] at t = 0: the active clutch clamped in a steady start
    (``initial.kind: steady``), both open from rest. Every runner starts from these."""
    f = [0.0, 0.0]
    ic = cfg.scenario.initial
    if ic.kind == "steady":
        f[ic.active_clutch - 1] = cfg.scenario.controller.clutch_clamp_force_n
    return f[0], f[1]
