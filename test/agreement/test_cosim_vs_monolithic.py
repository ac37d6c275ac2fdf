"""Agreement tier: in-process co-simulation runner vs the monolithic reference solver.

Same physics, two compositions: the jerk metrics of every event window must agree (docs/cosim.md).
"""

import numpy as np
import pytest

from dct_mount_sim.cosim.runner import run_cosim
from dct_mount_sim.metrics import compute_metrics
from dct_mount_sim.params import load_config
from dct_mount_sim.solvers.monolithic import run_monolithic

pytestmark = pytest.mark.slow

TOLERANCE = 0.05  # relative error of each window metric at the default communication step


@pytest.mark.parametrize("scenario, overrides", [
    ("start", ()), ("shift", ()), ("tip_in_out", ()),
    # the wheel's own DOF crosses the half-shaft cut
    ("start", ("vehicle.tyre_model=slip",)), ("shift", ("vehicle.tyre_model=slip",)),
    ("tip_in_out", ("vehicle.tyre_model=slip",)),
    # the constant mean mesh stiffness (the default has the ripple, whose mesh-frequency jerk needs
    # the runners' slow states together)
    ("start", ("gears.mesh_harmonics=0",)), ("shift", ("gears.mesh_harmonics=0",)),
    ("tip_in_out", ("gears.mesh_harmonics=0",)),
], ids=["start", "shift", "tip_in_out", "start-slip_tyre", "shift-slip_tyre", "tip_in_out-slip_tyre",
        "start-mean_stiffness", "shift-mean_stiffness", "tip_in_out-mean_stiffness"])
@pytest.mark.parametrize("no_mount", [False, True], ids=["6dof", "rigid"])
def test_metrics_agree(scenario, overrides, no_mount):
    cfg = load_config(scenario, list(overrides), no_mount=no_mount)
    mono = run_monolithic(cfg)
    cos = run_cosim(cfg)
    assert np.allclose(mono.time, cos.time)
    ma = compute_metrics(mono.time, mono.signals["jerk_m_s3"], cfg.scenario)
    mb = compute_metrics(cos.time, cos.signals["jerk_m_s3"], cfg.scenario)
    for window in ma:
        for key in ("jerk_amplitude_m_s3", "jerk_max_abs_m_s3"):
            rel = abs(mb[window][key] / ma[window][key] - 1.0)
            assert rel <= TOLERANCE, f"{scenario}/{cfg.mount_mode}/{window}/{key}: {rel:.3%} > {TOLERANCE:.0%}"
    # the slow signals agree closely along the whole run
    v = mono.signals["vehicle_speed_m_s"]
    assert np.max(np.abs(v - cos.signals["vehicle_speed_m_s"])) < 0.01 * max(1.0, np.max(np.abs(v)))
    for flag in ("clutch1_locked", "clutch2_locked"):  # same clutch states, up to a few ms at the edges
        assert np.mean(mono.signals[flag] != cos.signals[flag]) < 0.005
