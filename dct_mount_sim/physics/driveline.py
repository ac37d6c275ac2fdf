"""The DCT torsional chain, paper eqs. (18)-(32) and the half shaft of eq. (32)-(33).

Degrees of freedom (unfolded angles: every rotor's positive direction is the one in which
it turns when the vehicle drives forward; ``ROTOR_SIGN`` gives the physical direction about
the crank axis, -1 after one gear mesh):

====  ==================  =========================================
idx   name                coupling
====  ==================  =========================================
0     crank               T_e; k1 to 1
1     dmf_primary         DMF spring + damper to 2
2     dmf_secondary       k3 to 3
3     clutch_drum         clutch 1 to 4, clutch 2 to 8
4     clutch1_disc        k4 to 5
5     input_gear1         mesh (odd gear) to 6
6     countershaft1       k6 to 7
7     fd_pinion1          final-drive mesh 1 to 12
8     clutch2_disc        k5 to 9
9     input_gear2         mesh (even gear) to 10
10    countershaft2       k7 to 11
11    fd_pinion2          final-drive mesh 2 to 12
12    ring_gear           k8 to 13
13    differential        k9 to 14
14    hub                 half shaft k10, c10 to the wheel
====  ==================  =========================================

Housing reaction: the rotors' angular momentum about the crank axis is
``H = sum_j s_j I_j omega_j``; everything that acts on the rotors except the half shaft
comes from the powertrain housing, so the moment the rotors put on the housing is
``M_h = -dH/dt - T_hs``. In steady driving ``M_h = -T_hs`` (the mounts carry the half-shaft
torque); engine torque fluctuation reaches the housing through ``I_e d(omega_e)/dt``.
This replaces eq. (17), which is the gearbox-only form (see docs/model.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Config
from .clutch import friction_radius, slip_torque, static_capacity
from .dmf import dmf_spring_torque
from .gears import G_A0, G_C, G_ENGAGED, G_KMEAN, G_R1, G_R2, build_gear_table, gear_slot, mesh_force

N_ROTORS = 15
ROTOR_NAMES = (
    "crank", "dmf_primary", "dmf_secondary", "clutch_drum", "clutch1_disc", "input_gear1",
    "countershaft1", "fd_pinion1", "clutch2_disc", "input_gear2", "countershaft2", "fd_pinion2",
    "ring_gear", "differential", "hub",
)
ROTOR_SIGN = np.array([1, 1, 1, 1, 1, 1, -1, -1, 1, 1, -1, -1, 1, 1, 1], dtype=np.float64)
DRUM, DISC1, DISC2, PINION1, COUNTER1, FDP1, PINION2, COUNTER2, FDP2, RING, HUB = 3, 4, 8, 5, 6, 7, 9, 10, 11, 12, 14
DISC = (DISC1, DISC2)
# shaft springs (rotor i, rotor j), in the order of ``DrivelineData.springs``; the kernels'
# unrolled torque sum (:func:`chain_torques`) assumes exactly this list
SPRING_PAIRS = ((0, 1), (2, 3), (4, 5), (6, 7), (8, 9), (10, 11), (12, 13), (13, 14))
# gear meshes (driving rotor, driven rotor) in the rows of :func:`active_meshes`
MESH_PAIRS = ((PINION1, COUNTER1), (PINION2, COUNTER2), (FDP1, RING), (FDP2, RING))
MESH_I = tuple(p[0] for p in MESH_PAIRS)
MESH_J = tuple(p[1] for p in MESH_PAIRS)
PINION = (PINION1, PINION2)
COUNTER = (COUNTER1, COUNTER2)

# packed scalar parameters
D_K10, D_C10, D_DMF_C, D_CL_N, D_CL_R, D_MU_S, D_MU_K, D_STRIBECK, D_LOCK_TOL, D_BREAKAWAY = range(10)
N_DP = 10

# mode vector: locked flags, friction directions, previous slips; per locked clutch the
# pre-sliding speed [rad/s] and displacement [rad] that the torque above the static capacity
# has driven (zero while the needed torque is within the capacity)
M_LOCK1, M_LOCK2, M_DIR1, M_DIR2, M_SLIP1, M_SLIP2, M_PSV1, M_PSV2, M_PSD1, M_PSD2 = range(10)
N_MODE = 10


class DrivelineData:
    """Packed, immutable arrays the kernels need (built once per config)."""

    def __init__(self, cfg: Config):
        d = cfg.driveline
        self.inertia = np.array([
            d.inertia_crank_kg_m2, d.inertia_dmf_primary_kg_m2, d.inertia_dmf_secondary_kg_m2,
            d.inertia_clutch_drum_kg_m2, d.inertia_clutch1_disc_kg_m2, d.inertia_input_gear1_kg_m2,
            d.inertia_countershaft1_kg_m2, d.inertia_fd_pinion1_kg_m2, d.inertia_clutch2_disc_kg_m2,
            d.inertia_input_gear2_kg_m2, d.inertia_countershaft2_kg_m2, d.inertia_fd_pinion2_kg_m2,
            d.inertia_ring_gear_kg_m2, d.inertia_differential_kg_m2, d.inertia_hub_kg_m2,
        ])
        ks = (d.k1_n_m_per_rad, d.k3_n_m_per_rad, d.k4_n_m_per_rad, d.k6_n_m_per_rad, d.k5_n_m_per_rad,
              d.k7_n_m_per_rad, d.k8_n_m_per_rad, d.k9_n_m_per_rad)
        pairs = tuple((i, j, k) for (i, j), k in zip(SPRING_PAIRS, ks, strict=True))
        self.springs = np.zeros((len(pairs), 4))
        for n, (i, j, k) in enumerate(pairs):
            ieq = self.inertia[i] * self.inertia[j] / (self.inertia[i] + self.inertia[j])
            self.springs[n] = (i, j, k, 2.0 * d.shaft_damping_ratio * math.sqrt(k * ieq))
        self.stage_angles = np.asarray(d.dmf_stage_angles_rad, float)
        self.stage_stiffness = np.asarray(d.dmf_stage_stiffness_n_m_per_rad, float)
        c = cfg.clutch
        self.dp = np.zeros(N_DP)
        self.dp[D_K10] = d.k10_n_m_per_rad
        # half-shaft damping: Table A1's c_10 plus the lumped tyre-slip damping of the rigid tyre;
        # the slip tyre damps through its own slip, c_10 alone (docs/model.md, "Tyre")
        if cfg.vehicle.tyre_model == "slip":
            self.dp[D_C10] = d.c10_n_m_s_per_rad
        else:
            self.dp[D_C10] = d.c10_n_m_s_per_rad + cfg.vehicle.tire_slip_damping_n_m_s_per_rad
        self.dp[D_DMF_C] = d.dmf_damping_n_m_s_per_rad
        self.dp[D_CL_N] = c.friction_surfaces
        self.dp[D_CL_R] = friction_radius(c.inner_radius_m, c.outer_radius_m)
        self.dp[D_MU_S] = c.mu_static
        self.dp[D_MU_K] = c.mu_kinetic
        self.dp[D_STRIBECK] = c.stribeck_speed_rad_per_s
        self.dp[D_LOCK_TOL] = c.lock_slip_tolerance_rad_per_s
        self.dp[D_BREAKAWAY] = c.breakaway_displacement_m / self.dp[D_CL_R]  # at the friction radius [rad]
        self.gear_table, self.fd_table = build_gear_table(cfg)
        v = cfg.vehicle
        self.vehicle_inertia = v.wheel_inertia_kg_m2 + v.body_mass_kg * v.wheel_radius_m**2  # rigid tyre, at the wheel
        self.mesh_mode_hz = mesh_mode_damping(self, cfg.gears.mesh_damping_ratio)
        self.sign = ROTOR_SIGN.copy()


# --- linearised chain: mesh modes and mesh damping ------------------------------------------------

# the launch configuration the mesh modes are computed in: odd path in gear 1, even path in gear 2
MODE_GEARS = (1, 2)
MESH_MODE_SHARE = 1.0 / 3.0
"""A mesh's mode is the lowest mode of the chain holding at least this share of its strain
energy in that mesh (:func:`mesh_mode_damping`)."""


def chain_matrices(dd: DrivelineData, slot1: int, slot2: int, peak: bool = False, lock=(False, False)):
    """Linearised torsional chain on a rigid mount: inertias (16,) (the 15 rotors and the vehicle
    at the wheel, rigid tyre), stiffness and damping matrices (16, 16) and the elements as
    ``(name, i, j, k, c, r_i, r_j)`` (deflection ``r_i theta_i - r_j theta_j``).

    Gear meshes of slots ``slot1`` (odd path) and ``slot2`` (even path) and both final drives at
    their mean stiffness (``peak``: mean plus the sum of the harmonic amplitudes); DMF first stage
    (``peak``: the stiffest stage); locked clutches (``lock``) as a stiff link drum-disc.
    """
    n = N_ROTORS + 1
    inertia = np.append(dd.inertia, dd.vehicle_inertia)
    names = ("k1", "k3", "k4", "k6", "k5", "k7", "k8", "k9")
    el = [(nm, int(i), int(j), k, c, 1.0, 1.0) for nm, (i, j, k, c) in zip(names, dd.springs, strict=True)]
    el.append(("dmf", 1, 2, float(np.max(dd.stage_stiffness) if peak else dd.stage_stiffness[0]), dd.dp[D_DMF_C],
               1.0, 1.0))
    rows = (("gear mesh 1", PINION1, COUNTER1, dd.gear_table[0, slot1]),
            ("gear mesh 2", PINION2, COUNTER2, dd.gear_table[1, slot2]),
            ("final drive 1", FDP1, RING, dd.fd_table[0]), ("final drive 2", FDP2, RING, dd.fd_table[1]))
    for nm, i, j, row in rows:
        if row[G_ENGAGED]:
            k = row[G_KMEAN] + (float(np.sum(np.abs(row[G_A0:]))) if peak else 0.0)
            el.append((nm, i, j, k, row[G_C], row[G_R1], row[G_R2]))
    el.append(("k10", HUB, N_ROTORS, dd.dp[D_K10], dd.dp[D_C10], 1.0, 1.0))
    for c in range(2):
        if lock[c]:
            el.append((f"clutch {c + 1}", DRUM, DISC[c], 1e3 * float(np.max(dd.springs[:, 2])), 0.0, 1.0, 1.0))
    kk = np.zeros((n, n))
    cc = np.zeros((n, n))
    for _, i, j, k, c, ri, rj in el:
        for mat, v in ((kk, k), (cc, c)):
            mat[i, i] += v * ri * ri
            mat[j, j] += v * rj * rj
            mat[i, j] -= v * ri * rj
            mat[j, i] -= v * ri * rj
    return inertia, kk, cc, el


def chain_modes(dd: DrivelineData, slot1: int, slot2: int, lock=(False, False)):
    """Undamped modes of :func:`chain_matrices` (mean stiffness): frequencies [Hz] (ascending,
    rigid-body modes left out) and, per mode, the share of the strain energy in each element
    (dict name -> share)."""
    inertia, kk, _, el = chain_matrices(dd, slot1, slot2, lock=lock)
    ms = 1.0 / np.sqrt(inertia)
    w2, u = np.linalg.eigh(kk * ms[:, None] * ms[None, :])
    freqs, shares = [], []
    for m in range(len(w2)):
        if w2[m] <= 1e-6 * w2[-1] or w2[m] < 1.0:
            continue
        phi = u[:, m] * ms
        se = {nm: 0.5 * k * (ri * phi[i] - rj * phi[j]) ** 2 for nm, i, j, k, _, ri, rj in el}
        tot = sum(se.values())
        freqs.append(math.sqrt(w2[m]) / (2.0 * math.pi))
        shares.append({nm: v / tot for nm, v in se.items()})
    return freqs, shares


def mesh_mode_damping(dd: DrivelineData, zeta: float):
    """Set the mesh damping (column ``G_C`` of ``dd.gear_table`` and ``dd.fd_table``) from a
    damping ratio ``zeta`` on each mesh's mode in the assembled chain: ``c = 2 zeta k_mean / w_m``,
    ``w_m`` the lowest natural frequency of the chain (clutches open, launch gears
    :data:`MODE_GEARS`, the pair itself in place of its path's launch gear) whose mode holds at
    least :data:`MESH_MODE_SHARE` of its strain energy in that mesh (the mode's own modal mass
    on the line of action is ``k / w_m^2``, so ``c = 2 zeta sqrt(k m)``). Every higher mode
    dominated by the mesh gets at least ``zeta``.

    Returns the mesh-mode frequencies [Hz]: dict ``(path, slot)`` -> Hz (slot -1: final drive).
    """
    if zeta == 0.0:
        return {}
    launch = (gear_slot(0, MODE_GEARS[0]), gear_slot(1, MODE_GEARS[1]))
    todo = [((p, s), (s if p == 0 else launch[0], s if p == 1 else launch[1]), f"gear mesh {p + 1}")
            for p in (0, 1) for s in range(dd.gear_table.shape[1]) if dd.gear_table[p, s, G_ENGAGED]]
    todo += [((p, -1), launch, f"final drive {p + 1}") for p in (0, 1)]
    cache = {}
    out = {}
    for key, slots, name in todo:
        if slots not in cache:
            cache[slots] = chain_modes(dd, *slots)
        freqs, shares = cache[slots]
        f = next((f for f, sh in zip(freqs, shares, strict=True) if sh.get(name, 0.0) >= MESH_MODE_SHARE), None)
        if f is None:  # no mode dominated by the mesh: the one with its largest share
            f = freqs[int(np.argmax([sh.get(name, 0.0) for sh in shares]))]
        out[key] = f
    for (p, s), f in out.items():
        row = dd.gear_table[p, s] if s >= 0 else dd.fd_table[p]
        row[G_C] = 2.0 * zeta * row[G_KMEAN] / (2.0 * math.pi * f)
    return out


# --- hot-path cores -------------------------------------------------------------------------
# Scalar-in / tuple-out functions: the solver kernels call them at every stage without array
# views or temporaries (numba would reference-count each view, which costs more than
# the physics). The array-based functions further down wrap them with the original API.


@njit(cache=True, inline="always", error_model="numpy")
def active_meshes(gt, fd, slot1, slot2, mt):
    """Copy the rows of the four meshes in use into ``mt`` (4, G_A0 + L): gear mesh of the odd
    shaft (slot ``slot1``), of the even shaft (``slot2``), final drive 1, final drive 2."""
    for c in range(mt.shape[1]):
        mt[0, c] = gt[0, slot1, c]
        mt[1, c] = gt[1, slot2, c]
        mt[2, c] = fd[0, c]
        mt[3, c] = fd[1, c]


@njit(cache=True, inline="always", error_model="numpy")
def chain_torques(th, io, om, vo, t_engine, th_w, om_w, dp, springs, st_a, st_k, mt, tau):
    """Every torque on the rotors except the clutch torques [N m] into ``tau`` (15,).

    Angles are ``th[io:io + 15]``, speeds ``om[vo:vo + 15]`` (both may be the same array);
    ``mt`` the active mesh rows (:func:`active_meshes`). Returns the half-shaft torque (hub ->
    wheel, positive when driving).
    """
    th0, th1, th2, th3, th4 = th[io], th[io + 1], th[io + 2], th[io + 3], th[io + 4]
    th5, th6, th7, th8, th9 = th[io + 5], th[io + 6], th[io + 7], th[io + 8], th[io + 9]
    th10, th11, th12, th13, th14 = th[io + 10], th[io + 11], th[io + 12], th[io + 13], th[io + 14]
    om0, om1, om2, om3, om4 = om[vo], om[vo + 1], om[vo + 2], om[vo + 3], om[vo + 4]
    om5, om6, om7, om8, om9 = om[vo + 5], om[vo + 6], om[vo + 7], om[vo + 8], om[vo + 9]
    om10, om11, om12, om13, om14 = om[vo + 10], om[vo + 11], om[vo + 12], om[vo + 13], om[vo + 14]
    # shaft springs of SPRING_PAIRS (torque from rotor i to rotor j)
    s0 = springs[0, 2] * (th0 - th1) + springs[0, 3] * (om0 - om1)
    s1 = springs[1, 2] * (th2 - th3) + springs[1, 3] * (om2 - om3)
    s2 = springs[2, 2] * (th4 - th5) + springs[2, 3] * (om4 - om5)
    s3 = springs[3, 2] * (th6 - th7) + springs[3, 3] * (om6 - om7)
    s4 = springs[4, 2] * (th8 - th9) + springs[4, 3] * (om8 - om9)
    s5 = springs[5, 2] * (th10 - th11) + springs[5, 3] * (om10 - om11)
    s6 = springs[6, 2] * (th12 - th13) + springs[6, 3] * (om12 - om13)
    s7 = springs[7, 2] * (th13 - th14) + springs[7, 3] * (om13 - om14)
    td = dmf_spring_torque(th1 - th2, st_a, st_k) + dp[D_DMF_C] * (om1 - om2)
    t_hs = dp[D_K10] * (th14 - th_w) + dp[D_C10] * (om14 - om_w)
    tau[0] = t_engine - s0
    tau[1] = s0 - td
    tau[2] = td - s1
    tau[3] = s1
    tau[4] = -s2
    tau[5] = s2
    tau[6] = -s3
    tau[7] = s3
    tau[8] = -s4
    tau[9] = s4
    tau[10] = -s5
    tau[11] = s5
    tau[12] = -s6
    tau[13] = s6 - s7
    tau[14] = s7 - t_hs
    # meshes of MESH_PAIRS (driving rotor i, driven rotor j; row m of mt)
    for m in range(4):
        i = MESH_I[m]
        j = MESH_J[m]
        f = mesh_force(mt, m, th[io + i], th[io + j], om[vo + i], om[vo + j])
        tau[i] -= mt[m, G_R1] * f
        tau[j] += mt[m, G_R2] * f
    return t_hs


@njit(cache=True, inline="always", error_model="numpy")
def clutch_torques_s(om3, om4, om8, tau3, tau4, tau8, fn1, fn2, lock1, lock2, dir1, dir2, inertia, dp):
    """Clutch torques (drum -> disc) [N m] (eqs. (4), (6)) from the drum / disc speeds, the
    torques on drum and discs without the clutches, the normal forces and the modes."""
    idr = inertia[3]
    i1 = inertia[4]
    i2 = inertia[8]
    nsurf = dp[D_CL_N]
    rad = dp[D_CL_R]
    t1 = 0.0
    t2 = 0.0
    for c in range(2):  # slipping clutches: friction torque
        if not (lock1 if c == 0 else lock2):
            t = slip_torque(om3 - (om4 if c == 0 else om8), dir1 if c == 0 else dir2, fn1 if c == 0 else fn2, nsurf,
                            rad, dp[D_MU_S], dp[D_MU_K], dp[D_STRIBECK], dp[D_LOCK_TOL])
            if c == 0:
                t1 = t
            else:
                t2 = t
    if lock1 and lock2:
        a11 = 1.0 / idr + 1.0 / i1
        a12 = 1.0 / idr
        a22 = 1.0 / idr + 1.0 / i2
        b1 = tau3 / idr - tau4 / i1
        b2 = tau3 / idr - tau8 / i2
        det = a11 * a22 - a12 * a12
        t1 = (b1 * a22 - a12 * b2) / det
        t2 = (a11 * b2 - a12 * b1) / det
    elif lock1:
        t1 = (i1 * (tau3 - t2) - idr * tau4) / (idr + i1)
    elif lock2:
        t2 = (i2 * (tau3 - t1) - idr * tau8) / (idr + i2)
    return t1, t2


@njit(cache=True, inline="always", error_model="numpy")
def chain_dynamics(th, io, om, vo, t_engine, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k, inertia, sign,
                   mt, tau):
    """Torsional chain with the clutches: ``tau`` (15,) receives the net rotor torques (the
    accelerations are ``tau[n] / inertia[n]``).

    Returns ``(t_hs, m_h, t_c1, t_c2)``.
    """
    t_hs = chain_torques(th, io, om, vo, t_engine, th_w, om_w, dp, springs, st_a, st_k, mt, tau)
    t1, t2 = clutch_torques_s(om[vo + 3], om[vo + 4], om[vo + 8], tau[3], tau[4], tau[8], fn1, fn2,
                              mode[M_LOCK1] > 0.5, mode[M_LOCK2] > 0.5, mode[M_DIR1], mode[M_DIR2], inertia, dp)
    tau[3] -= t1 + t2
    tau[4] += t1
    tau[8] += t2
    dh = 0.0
    for n in range(N_ROTORS):
        dh += sign[n] * tau[n]
    # locked clutches: drum and disc share one acceleration (already equal by construction)
    return t_hs, -dh - t_hs, t1, t2


# --- array API (tests, initialisation, the rare clutch-mode update) ---------------------------


@njit(cache=True, inline="always", error_model="numpy")
def clutch_torques(om, tau, fn1, fn2, mode, inertia, dp):
    """Clutch torques (drum -> disc) [N m] for the current modes (eqs. (4), (6))."""
    return clutch_torques_s(om[3], om[4], om[8], tau[3], tau[4], tau[8], fn1, fn2, mode[M_LOCK1] > 0.5,
                            mode[M_LOCK2] > 0.5, mode[M_DIR1], mode[M_DIR2], inertia, dp)


@njit(cache=True, inline="always", error_model="numpy")
def update_clutch_modes_mt(th, om, t_engine, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k, inertia, mt, tau,
                           h):
    """Lock / unlock the clutches after a step (hybrid transitions). Modifies ``mode``, ``om``.

    * slipping -> locked when the slip crossed zero (changed sign since the last step, or came
      from outside the lock tolerance to within it) and the torque needed to stay locked is
      within the kinetic capacity (``mu_kinetic`` in place of ``mu_static``: the stick/slip
      hysteresis, a lock holds up to the static capacity but forms only below the sliding one);
      drum and disc speeds are merged conserving angular momentum.
      A clutch that has just broken away starts from zero slip: it does not relock until its
      slip has changed sign or left the tolerance band and come back (no lock at the same zero
      it broke away from).
    * locked -> slipping when the torque above the static capacity has moved the contact through
      its pre-sliding (breakaway) displacement ``dp[D_BREAKAWAY]`` [rad]: while the needed torque
      ``T`` exceeds the capacity ``C``, the excess drives the relative motion the friction no
      longer holds, ``v += h (|T| - C) / I_rel``, ``z += h v`` (``I_rel`` the reduced inertia
      of drum side and disc); the clutch breaks away when ``z`` exceeds the breakaway
      displacement, and ``v = z = 0`` again as soon as ``|T| <= C`` (the pre-sliding is elastic).
      A sub-millisecond peak of the needed torque above the capacity does not break the lock; a
      sustained excess does within about a millisecond. The friction direction is that of the
      needed torque, so the transmitted torque is continuous.

    ``h`` is the step [s] since the last update (the update runs after every step while a locked
    clutch has a pre-sliding displacement or its needed torque is near the capacity).

    ``mt`` holds the active mesh rows (:func:`active_meshes`); allocates nothing. ``tau`` (15,)
    receives the rotor torques without the clutches.
    """
    chain_torques(th, 0, om, 0, t_engine, th_w, om_w, dp, springs, st_a, st_k, mt, tau)
    fns = (fn1, fn2)
    for c in range(2):
        disc = 4 if c == 0 else 8
        lk = M_LOCK1 + c
        dr = M_DIR1 + c
        ps = M_SLIP1 + c
        cap = static_capacity(fns[c], dp[D_CL_N], dp[D_CL_R], dp[D_MU_S])
        slip = om[3] - om[disc]
        was_locked = mode[lk] > 0.5
        prev = mode[ps]
        crossed = slip * prev < 0.0 or abs(slip) < dp[D_LOCK_TOL] <= abs(prev)
        if was_locked or (cap > 0.0 and crossed):
            # locked: may it stay so?  slipping with the slip crossing zero: may it lock?
            mode[lk] = 1.0
            t1, t2 = clutch_torques(om, tau, fn1, fn2, mode, inertia, dp)
            tc = t1 if c == 0 else t2
            if was_locked:
                if abs(tc) > cap * (1.0 + 1e-12):
                    other = 8 if c == 0 else 4
                    i_drum = inertia[3] + (inertia[other] if mode[M_LOCK1 + 1 - c] > 0.5 else 0.0)
                    mode[M_PSV1 + c] += h * (abs(tc) - cap) * (1.0 / i_drum + 1.0 / inertia[disc])
                    mode[M_PSD1 + c] += h * mode[M_PSV1 + c]
                    if mode[M_PSD1 + c] > dp[D_BREAKAWAY]:
                        mode[lk] = 0.0
                        mode[dr] = 1.0 if tc >= 0.0 else -1.0
                        mode[M_PSV1 + c] = 0.0
                        mode[M_PSD1 + c] = 0.0
                else:
                    mode[M_PSV1 + c] = 0.0
                    mode[M_PSD1 + c] = 0.0
            elif abs(tc) <= cap * dp[D_MU_K] / dp[D_MU_S]:
                other = 8 if c == 0 else 4
                other_locked = mode[M_LOCK1 + 1 - c] > 0.5
                mom = inertia[3] * om[3] + inertia[disc] * om[disc]  # angular momentum (h is the step)
                itot = inertia[3] + inertia[disc]
                if other_locked:
                    mom += inertia[other] * om[other]
                    itot += inertia[other]
                w = mom / itot
                om[3] = w
                om[disc] = w
                if other_locked:
                    om[other] = w
            else:
                mode[lk] = 0.0
        if not was_locked and mode[lk] < 0.5 and abs(slip) > dp[D_LOCK_TOL]:
            mode[dr] = 1.0 if slip > 0.0 else -1.0
        mode[ps] = om[3] - om[disc]


def preselect_gears(x, mode, slots, wanted_slots, clutch_forces, gear_table) -> None:
    """The gear-change rule of every runner (in place on the driveline state ``x`` (30,) and
    ``slots``): a path takes its wanted gear slot only while its clutch is unlocked and has no
    normal force (an open path), through :func:`apply_gear_change`."""
    for path in (0, 1):
        want = wanted_slots[path]
        if want != slots[path] and mode[M_LOCK1 + path] < 0.5 and clutch_forces[path] == 0.0:
            apply_gear_change(x[0:15], x[15:30], path, slots[path], want, gear_table)
            slots[path] = want


def apply_gear_change(th, om, path, old_slot, new_slot, gear_table):
    """Preselect a gear on an open path with an ideal synchroniser (in place).

    The free side (clutch disc and input gear of ``path``) is turned so that the mesh
    deflection and the disc-gear shaft twist are unchanged and its speed matches the new
    ratio: no torque step reaches the rest of the chain.
    """
    new = gear_table[path, new_slot]
    if new[G_ENGAGED] == 0.0:
        return
    old = gear_table[path, old_slot]
    g, d, c = PINION[path], COUNTER[path], DISC[path]
    delta = old[G_R1] * th[g] - old[G_R2] * th[d] if old[G_ENGAGED] else 0.0
    twist = th[c] - th[g]
    rel_w = om[c] - om[g]
    th[g] = (delta + new[G_R2] * th[d]) / new[G_R1]
    om[g] = new[G_R2] * om[d] / new[G_R1]
    th[c] = th[g] + twist
    om[c] = om[g] + rel_w


def _rk4_ray_limit(direction: complex) -> float:
    """Largest ``r`` with ``|R(r d)| <= 1`` for RK4's amplification ``R(z) = 1 + z + z^2/2 + z^3/6
    + z^4/24`` along the ray ``d`` (``|d| = 1``, ``Re d <= 0``), by bisection."""
    def amp(r):
        z = r * direction
        return abs(1.0 + z + z * z / 2.0 + z ** 3 / 6.0 + z ** 4 / 24.0)

    lo, hi = 0.0, 3.0
    if amp(hi) <= 1.0:
        return hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if amp(mid) <= 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def damped_rk4_step_limit(dd: DrivelineData, margin: float) -> tuple[float, float]:
    """Largest stable RK4 step [s] of the damped linearised chain (:func:`chain_matrices` at
    peak mesh stiffness, stiffest DMF stage, clutches open, every pair of engaged gears) with
    ``h |lambda|`` kept below ``margin`` times RK4's limit on each eigenvalue's ray, and the
    eigenvalue magnitude [rad/s] that sets it."""
    best, lam_max = math.inf, 0.0
    odd = [s for s in range(dd.gear_table.shape[1]) if dd.gear_table[0, s, G_ENGAGED]]
    even = [s for s in range(dd.gear_table.shape[1]) if dd.gear_table[1, s, G_ENGAGED]]
    for s1 in odd:
        for s2 in even:
            inertia, kk, cc, _ = chain_matrices(dd, s1, s2, peak=True)
            n = len(inertia)
            a = np.zeros((2 * n, 2 * n))
            a[:n, n:] = np.eye(n)
            a[n:, :n] = -kk / inertia[:, None]
            a[n:, n:] = -cc / inertia[:, None]
            for lam in np.linalg.eigvals(a):
                mag = abs(lam)
                if mag < 1.0:
                    continue
                d = complex(min(lam.real, 0.0), lam.imag) / mag
                h = margin * _rk4_ray_limit(d) / mag
                if h < best:
                    best, lam_max = h, mag
    return best, lam_max


def mesh_ripple_table(cfg: Config) -> list[dict]:
    """Per gear pair (gears 1-7, reverse, both final drives): pinion teeth, transverse contact and
    overlap ratio from the geometry, mean mesh stiffness [N/m], peak-to-peak stiffness ripple
    over the mean [%], the mesh mode's frequency [Hz] and the mesh damping [N s/m]."""
    from .gears import pair_geometries, stiffness_ripple

    dd = DrivelineData(cfg)
    rows = []
    for p in pair_geometries(cfg):
        row = dd.gear_table[p.path, p.slot] if p.slot >= 0 else dd.fd_table[p.path]
        rows.append({"pair": p.name, "pinion_teeth": float(p.z1), "contact_ratio": p.eps_alpha,
                     "overlap_ratio": p.eps_beta, "mean_stiffness_n_per_m": float(row[G_KMEAN]),
                     "ripple_percent": 100.0 * stiffness_ripple(row),
                     "mesh_mode_hz": float(dd.mesh_mode_hz.get((p.path, p.slot), float("nan"))),
                     "damping_n_s_per_m": float(row[G_C])})
    return rows
