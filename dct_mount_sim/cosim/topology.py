"""The wiring of a set of units and the one tick rule every runner follows.

A topology is a dict ``{unit name: Unit}``; units connect by port name (an input port reads
the output port of the same name, whose producer is unique). :func:`jacobi_tick` is the
co-simulation step: every unit steps tick ``n`` on the outputs all units gave after tick
``n - 1`` (their initial outputs for ``n = 0``). The in-process runner
(:mod:`dct_mount_sim.cosim.runner`) and the testing units' reference loop
(:mod:`dct_mount_sim.testing.units`) call it; the ROS participants apply the same rule one
unit per node, data-driven (docs/lockstep.md), and check their wiring with :func:`check_topology`.
"""

from __future__ import annotations


class TopologyError(ValueError):
    """Wiring error: a port produced twice, an input without producer, a size mismatch."""


def producers(units: dict) -> dict[str, str]:
    """Map output port name -> producing unit name (port names are unique across units)."""
    prod: dict[str, str] = {}
    for name, u in units.items():
        for p in u.outputs:
            if p.name in prod:
                raise TopologyError(f"port '{p.name}': produced by both {prod[p.name]} and {name}")
            prod[p.name] = name
    return prod


def consumers(units: dict) -> dict[str, list[str]]:
    """Map port name -> units that read it."""
    out: dict[str, list[str]] = {}
    for uname, unit in units.items():
        for spec in unit.inputs:
            out.setdefault(spec.name, []).append(uname)
    return out


def check_topology(units: dict) -> None:
    """Every input port has exactly one producer with the same size (TopologyError otherwise)."""
    prod = producers(units)
    sizes = {s.name: s.size for u in units.values() for s in u.outputs}
    for uname, unit in units.items():
        for spec in unit.inputs:
            if spec.name not in prod:
                raise TopologyError(f"{uname}: input port '{spec.name}' has no producer")
            if sizes[spec.name] != spec.size:
                raise TopologyError(
                    f"{uname}: input '{spec.name}' has size {spec.size}, producer gives {sizes[spec.name]}")


def initial_outputs(units: dict, states: dict) -> dict[str, dict]:
    """``{unit: {port: value}}`` of every unit's initial outputs (stamp 0)."""
    return {name: u.initial_outputs(states[name]) for name, u in units.items()}


def jacobi_tick(units: dict, states: dict, outputs: dict[str, dict], prod: dict[str, str]) -> dict[str, dict]:
    """One tick of every unit on the previous outputs ``outputs`` (``{unit: {port: value}}``);
    ``prod`` = :func:`producers` of ``units``. Returns the new ``{unit: {port: value}}``."""
    return {name: u.step(states[name], {p.name: outputs[prod[p.name]][p.name] for p in u.inputs})
            for name, u in units.items()}
