"""Synthetic vehicle measurements shared by the measurement tests (made once per session).

The "vehicle" is the simulator itself with known, changed parameters (VEHICLE_SET), run at
test time, so the tests hold whatever the physics is (:mod:`dct_mount_sim.testing.measurement`).
"""

from __future__ import annotations

import pytest

from dct_mount_sim.testing.measurement import DURATION, OFFSET_S, VEHICLE_SET


@pytest.fixture(scope="session")
def vehicle(tmp_path_factory):
    """(Synthetic, {kind: path}) of the start scenario's vehicle: MDF4, BLF, bus MDF4, DBC, map."""
    from dct_mount_sim.measurement import synth

    syn = synth.simulate_vehicle("start", [DURATION, *VEHICLE_SET], offset_s=OFFSET_S)
    paths = synth.write_all(syn, str(tmp_path_factory.mktemp("vehicle")))
    return syn, paths
