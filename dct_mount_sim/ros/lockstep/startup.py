"""Start-up of a lockstep run: the start-up limit and the warm-up of units with their tick-0 inputs."""

from __future__ import annotations

DEFAULT_STARTUP_TIMEOUT_S = 300.0
"""Wall seconds sim_clock waits for every participant to be ready (compiling every kernel on a
cold numba cache took 66-197 s on a loaded 2-core machine; the launcher does that before it
starts the nodes, a participant only if the cache is still cold; docs/lockstep.md, "Start-up")."""


def tick0_inputs(units: dict, unit_name: str) -> dict:
    """The inputs unit ``unit_name`` steps tick 0 with: its producers' initial outputs."""
    wanted = [s.name for s in units[unit_name].inputs]
    initial = {}
    for u in units.values():
        if any(s.name in wanted for s in u.outputs):
            initial.update(u.initial_outputs(u.initial_state()))
    return {name: initial[name] for name in wanted}


def warm_up_units(units: dict) -> None:
    """:meth:`~dct_mount_sim.cosim.unit.Unit.warm_up` of every unit with its tick-0 inputs."""
    for name, u in units.items():
        u.warm_up(u.initial_state(), tick0_inputs(units, name))
