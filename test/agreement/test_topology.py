"""The wiring rules and the one Jacobi tick (cosim/topology.py) every runner uses."""

from __future__ import annotations

import numpy as np
import pytest

from dct_mount_sim.cosim import topology
from dct_mount_sim.ros import backend as B
from dct_mount_sim.testing import units as tu


def _units():
    return tu.build_units(tu.load_config("dummy", ["scenario.duration_s=0.01"]))


def test_wiring_errors_name_the_port():
    units = _units()
    topology.check_topology(units)
    dup = dict(units, twin=units["driver"])
    with pytest.raises(topology.TopologyError, match="port 'driver_command': produced by both driver and twin"):
        topology.producers(dup)
    with pytest.raises(B.BackendError, match="produced by both"):  # the ROS side's error type
        B.check_topology(dup)
    no_ctrl = {k: v for k, v in units.items() if k != "shift_controller"}
    with pytest.raises(topology.TopologyError, match="engine: input port 'throttle_command' has no producer"):
        topology.check_topology(no_ctrl)


def test_jacobi_tick_reads_only_the_previous_outputs():
    """Every unit of tick n sees the outputs of tick n - 1, whatever the order of the units."""
    units = _units()
    prod = topology.producers(units)
    runs = []
    for order in (list(units), list(reversed(units))):
        us = {k: units[k] for k in order}
        states = {k: u.initial_state() for k, u in us.items()}
        cur = topology.initial_outputs(us, states)
        for _ in range(5):
            cur = topology.jacobi_tick(us, states, cur, prod)
        runs.append({k: {p: np.array(v) for p, v in o.items()} for k, o in cur.items()})
    for k in units:
        for p in runs[0][k]:
            assert np.array_equal(runs[0][k][p], runs[1][k][p]), (k, p)
