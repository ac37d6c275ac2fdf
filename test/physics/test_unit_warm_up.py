"""Unit warm-ups: everything the first steps need is loaded, the state is left as it was."""

from __future__ import annotations

import copy

import numpy as np

from dct_mount_sim.cosim.topology import initial_outputs, jacobi_tick, producers
from dct_mount_sim.cosim.units import build_units
from dct_mount_sim.params.loader import load_config


def test_warm_ups_leave_the_states_and_change_no_result():
    """Each unit's warm-up (the mount unit's steps twice, to reach its kernel) on tick-0 inputs
    leaves its state as it was: ten ticks after the warm-ups equal ten ticks without them."""
    cfg = load_config("start", overrides=["scenario.duration_s=0.02"])
    units = build_units(cfg)
    prod = producers(units)

    def run(warm: bool):
        states = {n: u.initial_state() for n, u in units.items()}
        out = initial_outputs(units, states)
        if warm:
            for n, u in units.items():
                before = copy.deepcopy(states[n])
                u.warm_up(states[n], {s.name: out[prod[s.name]][s.name] for s in u.inputs})
                assert states[n].tick == before.tick and np.array_equal(states[n].x, before.x), n
                assert set(states[n].discrete) == set(before.discrete), n
        rows = []
        for _ in range(10):
            out = jacobi_tick(units, states, out, prod)
            rows.append(np.concatenate([np.atleast_1d(v) for d in out.values() for v in d.values()]))
        return np.array(rows)

    assert np.array_equal(run(True), run(False))
