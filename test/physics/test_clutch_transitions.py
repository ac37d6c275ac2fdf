"""Clutch lock / unlock behaviour in whole runs (monolithic solver, 1 kHz samples).

A clutch locks when its slip crosses zero and unlocks when the torque the lock needs exceeds
the static capacity (docs/model.md, "Clutches"). Checked here: each engagement settles into
lock within 20 ms of the first lock (micro-slips while the needed torque sits at the capacity,
before the clamp force rises, are allowed: slip of a fraction of a rad/s, torque continuous); it
then stays locked until released; and the clutch torque has no spike at a transition: no 1 ms
change near a transition exceeds a quarter of the clutch's largest torque. (With the earlier
gear-mesh parameters the clutch chattered at lock with 115 N m jumps out of 242 N m.)
"""

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.solvers.monolithic import run_monolithic

SPIKE_FRACTION = 0.25
NEAR_S = 0.01
SETTLE_S = 0.02


@pytest.fixture(scope="module")
def runs():
    return {name: run_monolithic(load_config(name)) for name in ("start", "shift")}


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
    assert tr and tr[0][1] and 1.6 <= tr[0][0] <= 2.3, tr
    assert tr[-1][1] and tr[-1][0] - tr[0][0] < SETTLE_S, tr  # settles, then stays locked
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
    # clutch 1 unlocks during the torque phase and stays open
    assert tr1 and not tr1[-1][1] and tr1[-1][0] <= t_release + 0.01, tr1
    # clutch 2 locks by 3.1 s, settles within SETTLE_S, then stays locked
    assert tr2 and tr2[-1][1] and tr2[-1][0] - tr2[0][0] < SETTLE_S and tr2[-1][0] <= 3.1, tr2
    for clutch, tr in ((1, tr1), (2, tr2)):
        peak = np.max(np.abs(res.signals[f"clutch{clutch}_torque_n_m"]))
        for t, _ in tr:
            assert largest_jump_near(res, clutch, t) < SPIKE_FRACTION * peak, (clutch, t, peak)
