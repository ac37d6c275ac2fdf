"""Energy balance of the torsional chain, integrated with the real co-simulation kernel.

With every damper off, no engine torque (a zero torque waveform), the wheel held still and a
constant mesh stiffness (``mesh_harmonics = 0`` keeps the mean of eq. (9) only),
the chain is a conservative system: kinetic energy plus the energy of the shaft springs, the
DMF spring (:func:`dct_mount_sim.physics.dmf.dmf_spring_energy`), the meshes and the half
shaft stays constant. Open clutches carry no torque (zero normal force); a locked clutch is a
workless constraint. With the dampers on, the energy can only decrease.

The run uses :func:`dct_mount_sim.solvers.kernels.advance_driveline` (the kernel the driveline
unit and the ROS node use; its right-hand side is the one of the monolithic kernel) at
``h = 5e-7 s``. RK4 damps an undamped mode of frequency w by about ``(h w)^6 / 72`` of its
energy per step, so the drift that remains (4e-8 of the energy over 0.05 s here) shrinks like
``h^5``; a wrong torque or energy term would show at the percent level.

The slip tyre (``vehicle.tyre_model: slip``) is checked the same way on the mount / body kernel
(:func:`~dct_mount_sim.solvers.kernels.advance_mount`): the driven wheels on the half shaft, the
tyre and the body, whose stored energy plus the slip's dissipation stays constant.
"""

import dataclasses

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.params.schema import VehicleParams
from dct_mount_sim.physics.clutch import static_capacity
from dct_mount_sim.physics.dmf import dmf_spring_energy
from dct_mount_sim.physics.driveline import (
    D_C10,
    D_CL_N,
    D_CL_R,
    D_DMF_C,
    D_K10,
    D_MU_S,
    M_DIR1,
    M_LOCK1,
    M_SLIP1,
    MESH_PAIRS,
    N_MODE,
    DrivelineData,
)
from dct_mount_sim.physics.gears import G_A0, G_C, G_KMEAN, G_R1, G_R2, gear_slot
from dct_mount_sim.physics.vehicle import (
    N_MOUNT_STATES,
    S_KAPPA,
    S_OMW,
    S_THW,
    S_VV,
    V_CKAPPA,
    V_IW,
    V_MBODY,
    V_MPT,
    V_SIGMA,
    V_VMIN,
    MountVehicleData,
)
from dct_mount_sim.solvers.kernels import WHEEL_LEN, advance_driveline, advance_mount, torque_wave_len

H = 5e-7
T_END = 0.05
N_W = 21
SUB = 2000  # steps per window (one sample of the energy per millisecond)


def _config(damped: bool):
    ov = ["gears.mesh_harmonics=0", f"cosim.substep_s={H}", f"cosim.waveform_samples={N_W}"]
    if not damped:
        # mesh_damping_ratio must be > 0 (params.validate): 1e-300 is zero for every purpose
        ov += ["driveline.shaft_damping_ratio=0", "driveline.dmf_damping_n_m_s_per_rad=0",
               "driveline.c10_n_m_s_per_rad=0", "gears.mesh_damping_ratio=1e-300"]
        if "tire_slip_damping_n_m_s_per_rad" in {f.name for f in dataclasses.fields(VehicleParams)}:
            ov.append("vehicle.tire_slip_damping_n_m_s_per_rad=0")
    return load_config("start", ov)


def _mesh_rows(dd: DrivelineData, slots):
    return [dd.gear_table[0, slots[0]], dd.gear_table[1, slots[1]], dd.fd_table[0], dd.fd_table[1]]


def energy(x, dd: DrivelineData, slots) -> float:
    """Kinetic + spring + DMF + mesh + half-shaft energy [J] of the chain state ``x`` (30,),
    wheel held at angle 0."""
    th, om = x[:15], x[15:30]
    e = 0.5 * float(np.sum(dd.inertia * om * om))
    for i, j, k, _c in dd.springs:
        e += 0.5 * k * (th[int(i)] - th[int(j)]) ** 2
    e += dmf_spring_energy(th[1] - th[2], dd.stage_angles, dd.stage_stiffness)
    for row, (i, j) in zip(_mesh_rows(dd, slots), MESH_PAIRS, strict=True):
        assert row.shape[0] == G_A0  # constant mesh stiffness: no Fourier terms (mesh_harmonics = 0)
        e += 0.5 * row[G_KMEAN] * (row[G_R1] * th[i] - row[G_R2] * th[j]) ** 2
    e += 0.5 * dd.dp[D_K10] * th[14] ** 2
    return e


def _initial(dd: DrivelineData, locked: tuple[bool, bool], seed: int = 7):
    """Twisted springs and meshes, random speeds; locked clutches with equal drum/disc speed."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(-1e-3, 1e-3, 15)
    th[1] = th[2] + 0.05  # DMF twist inside its first stage (0.12 rad): a linear spring
    th[0] = th[1] + th[0]  # the crank-primary shaft keeps a small twist
    om = rng.uniform(-2.0, 2.0, 15)
    mode = np.zeros(N_MODE)
    for c, disc in enumerate((4, 8)):
        if locked[c]:
            om[disc] = om[3]
            mode[M_LOCK1 + c] = 1.0
        mode[M_SLIP1 + c] = om[3] - om[disc]
        mode[M_DIR1 + c] = 1.0 if om[3] >= om[disc] else -1.0
    return np.concatenate([th, om]), mode


def integrate(cfg, locked, damped, h=H):
    """Energy at every millisecond over T_END and the final clutch modes (RK4 step ``h``)."""
    dd = DrivelineData(cfg)
    slots = (gear_slot(0, 1), gear_slot(1, 2))
    if not damped:
        assert dd.dp[D_C10] == 0.0 and dd.dp[D_DMF_C] == 0.0 and np.all(dd.springs[:, 3] == 0.0)
        assert all(r[G_C] < 1e-250 for r in _mesh_rows(dd, slots))
    x, mode = _initial(dd, locked)
    # a locked clutch gets a normal force that holds every torque this state produces
    fn = [20000.0 if lk else 0.0 for lk in locked]
    for f in fn:
        if f:
            assert static_capacity(f, dd.dp[D_CL_N], dd.dp[D_CL_R], dd.dp[D_MU_S]) > 1000.0
    zero_wave = np.zeros(torque_wave_len(N_W))
    wheel = np.zeros(WHEEL_LEN)  # wheel and housing held: angle, speed and acceleration zero
    wave = np.empty(4 * N_W)  # hub angle, speed, acceleration, housing moment
    out = np.zeros(9)
    sub = int(round(SUB * H / h))
    h_comm = sub * h
    es = [energy(x, dd, slots)]
    for _ in range(int(round(T_END / h_comm))):
        ok = advance_driveline(x, sub, h, h_comm, zero_wave, N_W, wheel, fn[0], fn[1], slots[0], slots[1], mode,
                               dd.dp, dd.springs, dd.stage_angles, dd.stage_stiffness, dd.inertia, dd.sign,
                               dd.gear_table, dd.fd_table, cfg.vehicle.wheel_radius_m, wave, out)
        assert ok
        es.append(energy(x, dd, slots))
    return np.array(es), mode


@pytest.mark.parametrize("locked", [(False, False), (True, False), (False, True), (True, True)],
                         ids=["open", "clutch1_locked", "clutch2_locked", "both_locked"])
def test_undamped_chain_conserves_energy(locked):
    e, mode = integrate(_config(damped=False), locked, damped=False)
    assert e[0] > 1.0  # the state stores a few joules
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-6, np.max(np.abs(e - e[0])) / e[0]
    # the clutches kept their modes (an open clutch has no capacity, a locked one was never overloaded)
    assert mode[M_LOCK1] == float(locked[0]) and mode[M_LOCK1 + 1] == float(locked[1])


@pytest.mark.parametrize("locked", [(False, False), (True, False)], ids=["open", "clutch1_locked"])
def test_damped_chain_loses_energy_monotonically(locked):
    e, _ = integrate(_config(damped=True), locked, damped=True)
    assert np.all(np.diff(e) < 0.0)
    assert e[-1] < 0.9 * e[0]


def test_undamped_energy_error_is_rk4_truncation():
    """The remaining drift shrinks like h^5 (halving h: about 32 times less)."""
    cfg = _config(damped=False)
    drift = []
    for h in (2 * H, H):
        e, _ = integrate(cfg, (True, False), damped=False, h=h)
        drift.append(abs(e[-1] - e[0]) / e[0])
    assert 20.0 < drift[0] / drift[1] < 45.0, drift


# --- the slip tyre (vehicle.tyre_model: slip) --------------------------------------------------


def _tyre_energy(xm, mv, k10):
    """Half-shaft spring (hub held at angle 0) + wheel + body + tyre energy [J] of the mount / body
    states ``xm`` (17,) in the rigid-mount variant; the tyre stores ``C_kappa sigma kappa^2 / 2``
    (its force ``C_kappa kappa`` on a spring ``C_kappa / sigma`` in series with the slip)."""
    vp = mv.vp
    e = 0.5 * k10 * xm[S_THW] ** 2 + 0.5 * vp[V_IW] * xm[S_OMW] ** 2
    e += 0.5 * (vp[V_MBODY] + vp[V_MPT]) * xm[S_VV] ** 2
    return e + 0.5 * vp[V_CKAPPA] * vp[V_SIGMA] * xm[S_KAPPA] ** 2


def _tyre_dissipation_rate(xm, mv):
    """Power the transient slip dissipates [W]: ``C_kappa sqrt(v^2 + v_min^2) kappa^2``."""
    vp = mv.vp
    v = xm[S_VV]
    return vp[V_CKAPPA] * np.sqrt(v * v + vp[V_VMIN] ** 2) * xm[S_KAPPA] ** 2


def test_slip_tyre_energy_balance_closes():
    """Wheel on the half shaft (hub held, c_10 off), tyre and body (rigid mount, no road load):
    stored energy plus the energy the slip dissipated stays the initial energy, with the mount /
    body kernel the monolithic solver and the mount_vehicle unit use."""
    cfg = load_config("start", ["vehicle.tyre_model=slip", "driveline.c10_n_m_s_per_rad=0",
                                "vehicle.drag_coefficient=0", "vehicle.rolling_resistance=0"], no_mount=True)
    dd, mv = DrivelineData(cfg), MountVehicleData(cfg)
    assert dd.dp[D_C10] == 0.0  # the slip tyre adds no damper to c_10
    h = 1e-5
    xm = np.zeros(N_MOUNT_STATES)
    xm[S_VV] = 8.0
    xm[S_OMW] = 8.0 / cfg.vehicle.wheel_radius_m + 3.0  # the wheel spins up relative to the road
    xm[S_THW] = -0.01  # the half shaft twisted
    xm[S_KAPPA] = 0.01
    hub = np.zeros(4 * 2)  # hub angle, speed, acceleration, housing moment: all zero (2 samples)
    e0 = _tyre_energy(xm, mv, dd.dp[D_K10])
    dissipated = 0.0
    p_prev = _tyre_dissipation_rate(xm, mv)
    kmin = kmax = xm[S_KAPPA]
    for _ in range(20000):  # 0.2 s, one RK4 step per call
        assert advance_mount(xm, 1, h, h, hub, np.zeros(2), 2, dd.dp[D_K10], dd.dp[D_C10], mv.vp, mv.minv,
                             mv.stiffness, mv.damping, mv.e_crank, mv.e_cyl, mv.arm, np.zeros(4))
        p = _tyre_dissipation_rate(xm, mv)
        dissipated += 0.5 * h * (p + p_prev)
        p_prev = p
        kmin, kmax = min(kmin, xm[S_KAPPA]), max(kmax, xm[S_KAPPA])
    e = _tyre_energy(xm, mv, dd.dp[D_K10])
    assert kmin < 0.0 < kmax  # the wheel oscillated on the tyre and half shaft
    e_osc = e0 - 0.5 * (mv.vp[V_MBODY] + mv.vp[V_MPT]) * 8.0**2  # all but the body's kinetic energy
    assert dissipated > 0.05 * e_osc  # the slip damps it
    assert abs(e + dissipated - e0) < 1e-6 * e_osc, (e, dissipated, e0)
