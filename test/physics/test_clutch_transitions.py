"""Clutch lock / unlock behaviour in whole runs (monolithic solver, 1 kHz samples).

A clutch locks when its slip crosses zero with the torque the lock needs within the static
capacity, holds while that torque stays within it and unlocks only above it (docs/model.md,
"Clutches"). Checked here, in every scenario: each clutch locks once per engagement and is
released once (no lock-slip-lock or slip-lock-slip: successive transitions at least 20 ms
apart, with and without the mount); and the clutch torque has no spike at a transition: no 1 ms change near a transition
exceeds a quarter of the clutch's largest torque.
"""

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.solvers.monolithic import run_monolithic

SPIKE_FRACTION = 0.25
NEAR_S = 0.01
MIN_GAP_S = 0.02


@pytest.fixture(scope="module")
def runs():
    return {name: run_monolithic(load_config(name)) for name in ("start", "shift", "tip_in_out")}


def transitions(res, clutch: int):
    """(time s, new locked state) of every change of ``clutch{c}_locked``."""
    lk = res.signals[f"clutch{clutch}_locked"] > 0.5
    idx = np.flatnonzero(lk[1:] != lk[:-1]) + 1
    return [(float(res.time[i]), bool(lk[i])) for i in idx]


def largest_jump_near(res, clutch: int, t: float) -> float:
    torque = res.signals[f"clutch{clutch}_torque_n_m"]
    near = np.abs(res.time[1:] - t) <= NEAR_S
    return float(np.max(np.abs(np.diff(torque))[near]))


def test_launch_locks_without_spikes(runs):
    res = runs["start"]
    tr = transitions(res, 1)
    assert len(tr) == 1 and tr[0][1] and 1.6 <= tr[0][0] <= 2.3, tr  # locks once, then stays locked
    peak = np.max(np.abs(res.signals["clutch1_torque_n_m"]))
    for t, _ in tr:
        assert largest_jump_near(res, 1, t) < SPIKE_FRACTION * peak, (t, largest_jump_near(res, 1, t), peak)
    assert transitions(res, 2) == []  # clutch 2 stays open


def test_shift_hands_over_without_spikes(runs):
    res = runs["shift"]
    cfg = load_config("shift").scenario.controller
    t_release = cfg.shift_start_s + cfg.shift_torque_phase_s
    tr1 = [x for x in transitions(res, 1) if x[0] > cfg.shift_start_s]
    tr2 = transitions(res, 2)
    # clutch 1 unlocks once during the torque phase and stays open
    assert len(tr1) == 1 and not tr1[0][1] and tr1[0][0] <= t_release + 0.01, tr1
    # clutch 2 locks once, by 3.1 s, then stays locked
    assert len(tr2) == 1 and tr2[0][1] and tr2[0][0] <= 3.1, tr2
    for clutch, tr in ((1, tr1), (2, tr2)):
        peak = np.max(np.abs(res.signals[f"clutch{clutch}_torque_n_m"]))
        for t, _ in tr:
            assert largest_jump_near(res, clutch, t) < SPIKE_FRACTION * peak, (clutch, t, peak)


@pytest.fixture(scope="module")
def rigid_runs():
    """The same scenarios with the powertrain bolted to the body (``--no-mount``)."""
    return {name: run_monolithic(load_config(name, no_mount=True)) for name in ("start", "shift", "tip_in_out")}


@pytest.mark.parametrize("mount", ["6dof", "rigid"])
@pytest.mark.parametrize("name", ["start", "shift", "tip_in_out"])
def test_no_lock_slip_lock_within_20_ms(runs, rigid_runs, name, mount):
    res = (runs if mount == "6dof" else rigid_runs)[name]
    for clutch in (1, 2):
        times = [t for t, _ in transitions(res, clutch)]
        gaps = np.diff(times)
        assert np.all(gaps >= MIN_GAP_S), (name, clutch, transitions(res, clutch))
    if name == "tip_in_out":  # steady driving on clutch 1, tip-in and tip-out: the lock holds
        assert transitions(res, 1) == [] and transitions(res, 2) == []


def test_a_lock_in_the_same_update_leaves_the_other_clutchs_breakaway_to_the_step():
    """Clutch 1 locks in the update in which the locked clutch 2 carries more than its static
    capacity: clutch 2's pre-sliding advances by the step ``h`` only (under 1 urad after one
    1e-5 s step, far below the breakaway displacement), so it stays locked."""
    from dct_mount_sim.physics.driveline import (
        D_BREAKAWAY,
        M_LOCK1,
        M_LOCK2,
        M_PSD2,
        M_SLIP1,
        N_MODE,
        DrivelineData,
        active_meshes,
        update_clutch_modes_mt,
    )
    from dct_mount_sim.physics.gears import gear_slot

    dd = DrivelineData(load_config("start"))
    mt = np.empty((4, dd.gear_table.shape[2]))
    active_meshes(dd.gear_table, dd.fd_table, gear_slot(0, 1), gear_slot(1, 2), mt)
    th, om = np.zeros(15), np.zeros(15)
    th[8] = 1e-4  # clutch 2 disc against input gear 2: 87 N m on the locked pair
    om[4] = -0.005  # clutch 1 slip 0.005 rad/s, inside the lock tolerance, from 0.5 rad/s
    mode = np.zeros(N_MODE)
    mode[M_LOCK2] = 1.0
    mode[M_SLIP1] = 0.5
    h = 1e-5
    update_clutch_modes_mt(th, om, 0.0, 0.0, 0.0, 4500.0, 500.0, mode, dd.dp, dd.springs, dd.stage_angles,
                           dd.stage_stiffness, dd.inertia, mt, np.empty(15), h)
    assert mode[M_LOCK1] > 0.5  # clutch 1 locked in this update
    assert 0.0 < mode[M_PSD2] < 0.05 * dd.dp[D_BREAKAWAY]  # clutch 2 over its capacity, pre-sliding by h^2
    assert mode[M_LOCK2] > 0.5
