"""The frame term: rotor angles are relative to the powertrain housing, so the housing's angular
acceleration about the crank axis enters every rotor equation, ``I_j (d(omega_j)/dt + s_j
psi_dd) = tau_j`` (docs/model.md, "Housing moment").

Checked with both driveline kernels (the co-simulation / node kernel and the monolithic one):
a rotor group that no torque reaches (clutches open, springs relaxed, no engine torque) keeps
its absolute speed while the housing accelerates: its speed relative to the housing falls by
exactly the housing's rate, and its spring twists stay zero. Without the term the housing
would drag the free rotors with it.
"""

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.physics.steady import initial_state
from dct_mount_sim.physics.vehicle import N_MOUNT_STATES
from dct_mount_sim.plant import Plant
from dct_mount_sim.solvers.kernels import NX, WHEEL_LEN, advance_driveline, full_rhs, torque_wave_len
from dct_mount_sim.solvers.monolithic import kernel_args

CRANK_GROUP = [0, 1, 2, 3]  # crank, DMF primary, DMF secondary, clutch drum: no mesh, no clutch torque


@pytest.fixture(scope="module")
def plant():
    return Plant(load_config("start", ["gears.mesh_harmonics=0"]))


def _free_chain(plant, omega0):
    """Driveline state (30,): every rotor relaxed; the crank group spins at ``omega0`` relative to
    the housing, the rest stands; open clutches."""
    init = initial_state(plant.cfg, plant.driveline)
    x = np.zeros(30)
    x[15 + np.array(CRANK_GROUP)] = omega0
    mode = init.mode.copy()
    mode[:2] = 0.0  # both clutches slipping with zero normal force: open
    return x, mode, init.slots


def test_free_rotors_keep_their_absolute_speed_while_the_housing_accelerates(plant):
    dd = plant.driveline
    omega0, psi_dd, t_end = 80.0, 300.0, 0.01  # rad/s, rad/s^2, s
    x, mode, slots = _free_chain(plant, omega0)
    n_w = 21
    wheel = np.zeros(WHEEL_LEN)
    wheel[4] = psi_dd  # housing acceleration about the crank axis, no compliance term (g = 0)
    n_sub = 1000
    ok = advance_driveline(x, n_sub, t_end / n_sub, t_end, np.zeros(torque_wave_len(n_w)), n_w, wheel, 0.0, 0.0,
                           slots[0], slots[1], mode, dd.dp, dd.springs, dd.stage_angles, dd.stage_stiffness,
                           dd.inertia, dd.sign, dd.gear_table, dd.fd_table, plant.cfg.vehicle.wheel_radius_m,
                           np.empty(4 * n_w), np.zeros(9))
    assert ok
    rel = x[15 + np.array(CRANK_GROUP)]
    # relative speed = absolute (unchanged) - housing rate (psi_dd t); the frame term is not small
    assert np.allclose(rel, omega0 - psi_dd * t_end, rtol=0, atol=1e-6 * omega0), rel
    assert np.allclose(x[CRANK_GROUP] - x[CRANK_GROUP[0]], 0.0, atol=1e-9)  # no twist: no torque
    assert psi_dd * t_end > 1e4 * 1e-6 * omega0


def test_monolithic_rotor_acceleration_carries_the_housing_acceleration(plant):
    """Monolithic right-hand side: the housing is deflected on its mounts (the mounts accelerate
    it about the crank axis); the crank group's absolute acceleration, relative acceleration plus
    ``s_j psi_dd``, is the one of the undeflected housing."""
    eargs, dargs, margs = kernel_args(plant)
    e = plant.mount.e_crank
    dd = plant.driveline
    x0, mode, slots = _free_chain(plant, 80.0)
    xm = np.zeros(N_MOUNT_STATES)
    xm[3:6] = 0.01 * e  # 10 mrad about the crank axis
    out = np.zeros(8)

    def rhs(xm_):
        dx = np.zeros(NX)
        full_rhs(np.concatenate([x0, xm_]), 0.0, 0.0, 0.0, slots[0], slots[1], mode.copy(), *eargs, *dargs,
                 *margs, np.zeros(15), np.zeros(6), dx, out)
        return dx

    dx_tilted, dx_level = rhs(xm), rhs(np.zeros(N_MOUNT_STATES))
    psi_tilted, psi_level = float(dx_tilted[39:42] @ e), float(dx_level[39:42] @ e)
    assert abs(psi_tilted - psi_level) > 10.0  # the mounts accelerate the housing noticeably
    # the crank group's torques do not depend on the housing angle: same absolute accelerations
    abs_tilted = dx_tilted[15:30] + dd.sign * psi_tilted
    abs_level = dx_level[15:30] + dd.sign * psi_level
    assert np.allclose(abs_tilted[CRANK_GROUP], abs_level[CRANK_GROUP], rtol=1e-9, atol=1e-9)
    # ... while every rotor's acceleration relative to the housing moves by the housing's (all but
    # the hub, whose half shaft the housing angle twists)
    d_rel = dx_tilted[15:29] - dx_level[15:29]
    assert np.allclose(d_rel, -dd.sign[:14] * (psi_tilted - psi_level), rtol=1e-9, atol=1e-9)
