"""Vehicle body and the powertrain on its mounts: paper eqs. (16) and (33)-(39).

States ``x_m = (q (6), dq/dt (6), X_v, V_v, theta_w, omega_w, kappa)``: powertrain displacement
relative to the body (from static equilibrium), body position and speed, wheel angle and speed,
longitudinal tyre slip. ``vehicle.tyre_model``:

* ``rigid``: the wheels roll without slip (``theta_w = X_v / r_w``), so the wheels' inertia adds
  ``I_w / r_w^2`` to the body mass; the wheel states follow the body (``dtheta_w/dt = V_v / r_w``,
  ``domega_w/dt = a_v / r_w``, ``kappa = 0``) and the kernels read the wheel from ``X_v, V_v``.
* ``slip``: the driven wheels are their own rotational DOF, ``I_wd domega_w/dt = T_hs - F_x r_w``
  (``I_wd`` their share of ``I_w``), driven by
  the longitudinal tyre force ``F_x = C_kappa kappa`` with the transient slip (relaxation length
  ``sigma``) ``sigma dkappa/dt + sqrt(V_v^2 + v_min^2) kappa = omega_w r_w - V_v``; the body
  gets ``F_x`` instead of ``T_hs / r_w`` (and its mass only the other wheels' inertia).

Body:        ``m_v' a_v = F_x - F_load - F_mount,x``  (eq. (16), F_mount on the powertrain;
             ``F_x = T_hs / r_w`` for the rigid tyre)
Powertrain:  ``M (ddq + a_v e_x) = W_mount + W_ext``         (eqs. (34)-(39))
``W_mount = -K q - C dq/dt``; ``W_ext`` = housing moment along the crank axis plus the engine's
shaking force along the cylinder axis acting at the paper's arm ``A`` along the crank axis.

Rigid variant (``mount_mode == "rigid"``): ``q == 0``, ``(m_v' + m_p) a_v = F_x - F_load``;
the mount forces reported are the ones that hold the powertrain, distributed by stiffness.
Jerk is ``d a_v / dt`` computed analytically from the state derivative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Config
from .mounts import assemble, crank_axis_vector


def rotor_inertia_sum(cfg: Config) -> float:
    """Sum of the 15 driveline rotors' inertias [kg m^2] (Table A1), all spinning about axes
    parallel to the crank axis in the housing."""
    d = cfg.driveline
    return float(sum(getattr(d, f) for f in (
        "inertia_crank_kg_m2", "inertia_dmf_primary_kg_m2", "inertia_dmf_secondary_kg_m2",
        "inertia_clutch_drum_kg_m2", "inertia_clutch1_disc_kg_m2", "inertia_input_gear1_kg_m2",
        "inertia_countershaft1_kg_m2", "inertia_fd_pinion1_kg_m2", "inertia_clutch2_disc_kg_m2",
        "inertia_input_gear2_kg_m2", "inertia_countershaft2_kg_m2", "inertia_fd_pinion2_kg_m2",
        "inertia_ring_gear_kg_m2", "inertia_differential_kg_m2", "inertia_hub_kg_m2")))


def housing_mass_matrix(mass, e_crank, rotor_inertia):
    """The powertrain's 6x6 mass matrix without the rotors' spin inertia about the crank axis."""
    m = np.array(mass, dtype=float)
    m[3:, 3:] -= rotor_inertia * np.outer(e_crank, e_crank)
    return m


V_MBODY, V_MPT, V_RW, V_DRAG, V_ROLL, V_VEPS, V_GRADE, V_RIGID = range(8)
V_SLIP, V_CKAPPA, V_SIGMA, V_VMIN, V_IW = range(8, 13)  # slip tyre (flag, C_kappa, sigma, v_min, I_w)
N_VP = 13
N_MOUNT_STATES = 17
# mount / body state indices: q 0-5, dq 6-11, then these
S_XV, S_VV, S_THW, S_OMW, S_KAPPA = 12, 13, 14, 15, 16


class MountVehicleData:
    """Packed arrays of the powertrain-on-mounts and body subsystem."""

    def __init__(self, cfg: Config):
        v = cfg.vehicle
        mats = assemble(cfg)
        e = crank_axis_vector(cfg)
        # the housing alone: Table A2's inertia is the whole powertrain's, rotors included; the
        # rotors' own inertia about the crank axis enters through their equations (frame term),
        # so it leaves the housing's (docs/model.md, "Housing moment")
        self.rotor_inertia_kg_m2 = rotor_inertia_sum(cfg)
        self.mass = housing_mass_matrix(mats.mass, e, self.rotor_inertia_kg_m2)
        self.minv = np.linalg.inv(self.mass)
        self.stiffness = mats.stiffness
        self.damping = mats.damping
        self.kinv = np.linalg.inv(mats.stiffness)
        self.point_stiffness = mats.point_stiffness
        self.point_damping = mats.point_damping
        self.positions = mats.positions
        e = cfg.engine
        self.e_crank = crank_axis_vector(cfg)
        # cylinder axis: vertical, tilted about the crank axis by the installation angle
        tilt = e.cylinder_axis_tilt_rad
        up = np.array([0.0, 0.0, 1.0])
        fwd = np.cross(self.e_crank, up)
        self.e_cyl = math.cos(tilt) * up + math.sin(tilt) * fwd
        self.arm = e.shaking_force_arm_m * self.e_crank
        m_tot = v.body_mass_kg + cfg.mount.mass_kg
        self.vp = np.zeros(N_VP)
        slip = v.tyre_model == "slip"
        # the rigid tyre's wheels move with the body: their inertia is part of the body's mass; with
        # the slip tyre the driven wheels' share is the wheel DOF's, the rest rolls with the body
        i_body = (1.0 - v.driven_wheel_inertia_fraction) * v.wheel_inertia_kg_m2 if slip else v.wheel_inertia_kg_m2
        self.vp[V_MBODY] = v.body_mass_kg + i_body / v.wheel_radius_m**2
        self.vp[V_MPT] = cfg.mount.mass_kg
        self.vp[V_RW] = v.wheel_radius_m
        self.vp[V_DRAG] = 0.5 * v.air_density_kg_per_m3 * v.drag_coefficient * v.frontal_area_m2
        self.vp[V_ROLL] = v.rolling_resistance * m_tot * v.gravity_m_per_s2 * math.cos(v.grade_rad)
        self.vp[V_VEPS] = v.rolling_smoothing_speed_m_per_s
        self.vp[V_GRADE] = m_tot * v.gravity_m_per_s2 * math.sin(v.grade_rad)
        self.vp[V_RIGID] = 1.0 if cfg.mount_mode == "rigid" else 0.0
        self.vp[V_SLIP] = 1.0 if slip else 0.0
        self.vp[V_CKAPPA] = v.tyre_slip_stiffness_n
        self.vp[V_SIGMA] = v.tyre_relaxation_length_m
        self.vp[V_VMIN] = v.tyre_slip_min_speed_m_per_s
        self.vp[V_IW] = v.driven_wheel_inertia_fraction * v.wheel_inertia_kg_m2


@njit(cache=True, inline="always", error_model="numpy")
def road_load(v, vp):
    """Drag + rolling resistance + grade [N] and its derivative with respect to speed [N s/m]."""
    th = np.tanh(v / vp[V_VEPS])
    f = vp[V_DRAG] * v * abs(v) + vp[V_ROLL] * th + vp[V_GRADE]
    df = 2.0 * vp[V_DRAG] * abs(v) + vp[V_ROLL] * (1.0 - th * th) / vp[V_VEPS]
    return f, df


@njit(cache=True, inline="always", error_model="numpy")
def drive_force(x, o, t_hs, vp, dx, do):
    """Longitudinal force of the road on the body [N]. Slip tyre (``vp[V_SLIP]``): ``C_kappa kappa``,
    and the derivatives of the wheel angle, speed and slip into ``dx[do + 14:do + 17]``; rigid
    tyre: ``T_hs / r_w`` (its wheel derivatives need ``a_v``: :func:`rigid_wheel_rates`)."""
    if vp[V_SLIP] > 0.5:
        v = x[o + S_VV]
        om = x[o + S_OMW]
        kap = x[o + S_KAPPA]
        f_x = vp[V_CKAPPA] * kap
        dx[do + S_THW] = om
        dx[do + S_OMW] = (t_hs - f_x * vp[V_RW]) / vp[V_IW]
        dx[do + S_KAPPA] = (om * vp[V_RW] - v - math.sqrt(v * v + vp[V_VMIN] * vp[V_VMIN]) * kap) / vp[V_SIGMA]
        return f_x
    return t_hs / vp[V_RW]


@njit(cache=True, inline="always", error_model="numpy")
def rigid_wheel_rates(v, a_v, vp, dx, do):
    """Wheel states of the rigid tyre follow the body: ``V_v / r_w``, ``a_v / r_w``, no slip."""
    if vp[V_SLIP] < 0.5:
        dx[do + S_THW] = v / vp[V_RW]
        dx[do + S_OMW] = a_v / vp[V_RW]
        dx[do + S_KAPPA] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def wheel_motion(x, o, dx, do, a_v, vp):
    """Wheel angle [rad], speed [rad/s] and acceleration [rad/s^2] from the mount / body states
    ``x[o:o + 17]`` and their derivative ``dx[do:do + 17]``: the wheel states of the slip tyre,
    ``X_v, V_v, a_v`` over ``r_w`` for the rigid tyre."""
    if vp[V_SLIP] > 0.5:
        return x[o + S_THW], x[o + S_OMW], dx[do + S_OMW]
    rw = vp[V_RW]
    return x[o + S_XV] / rw, x[o + S_VV] / rw, a_v / rw


@njit(cache=True, inline="always", error_model="numpy")
def external_wrench(m_h, f_shake, e_crank, e_cyl, arm, w):
    """Wrench (6,) on the powertrain from the housing moment [N m] and shaking force [N]."""
    for k in range(3):
        w[k] = f_shake * e_cyl[k]
    w[3] = arm[1] * w[2] - arm[2] * w[1] + m_h * e_crank[0]
    w[4] = arm[2] * w[0] - arm[0] * w[2] + m_h * e_crank[1]
    w[5] = arm[0] * w[1] - arm[1] * w[0] + m_h * e_crank[2]


@njit(cache=True, inline="always", error_model="numpy")
def _net_drive_force(x, o, t_hs, vp, dx, do):
    """Drive force minus road load on the body [N] from the mount / body states ``x[o:o + 17]``;
    writes ``dX_v/dt`` and (slip tyre) the wheel and slip derivatives into ``dx[do:do + 17]``."""
    v = x[o + 13]
    f_load, _ = road_load(v, vp)
    dx[do + 12] = v
    return drive_force(x, o, t_hs, vp, dx, do) - f_load


@njit(cache=True, inline="always", error_model="numpy")
def _rigid_mount_rates(v, f_net, vp, dx, do):
    """Rigid variant: ``q == 0``, body and powertrain accelerate together under ``f_net`` [N];
    writes ``dx[do:do + 17]`` (but ``dX_v/dt`` and the slip tyre's rates) and returns ``a_v``."""
    a_v = f_net / (vp[V_MBODY] + vp[V_MPT])
    for k in range(12):
        dx[do + k] = 0.0
    dx[do + 13] = a_v
    rigid_wheel_rates(v, a_v, vp, dx, do)
    return a_v


@njit(cache=True, inline="always", error_model="numpy")
def _body_rates(v, a_v, vp, dx, do):
    """With ``dx[do + 6:do + 12]`` holding ``ddq + a_v e_x``: the relative ``ddq``, the body
    acceleration ``a_v`` and the rigid tyre's wheel rates; returns ``a_v``."""
    dx[do + 6] -= a_v
    dx[do + 13] = a_v
    rigid_wheel_rates(v, a_v, vp, dx, do)
    return a_v


N_MM_COLS = 14  # columns of the precomputed mount matrix (mount_precompute)


@njit(cache=True, error_model="numpy")
def mount_precompute(minv, kk, cc, e_crank, e_cyl, arm, mm):
    """Fill ``mm`` (7, 14) for :func:`mount_vehicle_fast`: rows 0-5 hold
    ``[M^-1 K | M^-1 C | M^-1 u_shake | M^-1 u_housing]`` (``u_*`` the wrench of a unit shaking
    force and of a unit housing moment, see :func:`external_wrench`), row 6 the x rows of K and
    C (the mount force on the powertrain in x)."""
    us = np.empty(6)
    uh = np.zeros(6)
    external_wrench(0.0, 1.0, e_crank, e_cyl, arm, us)
    external_wrench(1.0, 0.0, e_crank, e_cyl, arm, uh)
    for r in range(6):
        for c in range(6):
            a = 0.0
            b = 0.0
            for j in range(6):
                a += minv[r, j] * kk[j, c]
                b += minv[r, j] * cc[j, c]
            mm[r, c] = a
            mm[r, 6 + c] = b
        a = 0.0
        b = 0.0
        for j in range(6):
            a += minv[r, j] * us[j]
            b += minv[r, j] * uh[j]
        mm[r, 12] = a
        mm[r, 13] = b
    for c in range(6):
        mm[6, c] = kk[0, c]
        mm[6, 6 + c] = cc[0, c]
    mm[6, 12] = 0.0
    mm[6, 13] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def mount_vehicle_fast(x, o, t_hs, m_h, f_shake, vp, mm, dx, do):
    """:func:`mount_vehicle_deriv` with the matrices premultiplied by ``M^-1``
    (:func:`mount_precompute`; equal to round-off): states ``x[o:o + 17]``, derivative into
    ``dx[do:do + 17]``; returns the body acceleration [m/s^2]."""
    v = x[o + 13]
    f_net = _net_drive_force(x, o, t_hs, vp, dx, do)
    if vp[V_RIGID] > 0.5:
        return _rigid_mount_rates(v, f_net, vp, dx, do)
    f_mount_x = 0.0  # mount force on the powertrain in x: -(K q + C dq/dt)_x
    for c in range(12):
        f_mount_x -= mm[6, c] * x[o + c]
    a_v = (f_net - f_mount_x) / vp[V_MBODY]
    for r in range(6):
        dx[do + r] = x[o + 6 + r]
        s = f_shake * mm[r, 12] + m_h * mm[r, 13]
        for c in range(12):
            s -= mm[r, c] * x[o + c]
        dx[do + 6 + r] = s
    return _body_rates(v, a_v, vp, dx, do)


@njit(cache=True, inline="always", error_model="numpy")
def mount_vehicle_deriv(xm, t_hs, m_h, f_shake, vp, minv, kk, cc, e_crank, e_cyl, arm, w, dxm):
    """Derivative ``dxm`` (17,) of the mount/body states; returns the body acceleration [m/s^2].
    ``w`` (6,) is scratch. The reference form of :func:`mount_vehicle_fast` (``M^-1`` applied
    to the wrench, not premultiplied)."""
    v = xm[13]
    f_net = _net_drive_force(xm, 0, t_hs, vp, dxm, 0)
    if vp[V_RIGID] > 0.5:
        return _rigid_mount_rates(v, f_net, vp, dxm, 0)
    external_wrench(m_h, f_shake, e_crank, e_cyl, arm, w)
    for r in range(6):
        s = 0.0
        for c in range(6):
            s -= kk[r, c] * xm[c] + cc[r, c] * xm[6 + c]
        w[r] += s
    # w now holds W_mount + W_ext; w[0] - f_shake_x is the mount force on the powertrain in x
    f_mount_x = w[0] - f_shake * e_cyl[0]
    a_v = (f_net - f_mount_x) / vp[V_MBODY]
    for r in range(6):
        dxm[r] = xm[6 + r]
        s = 0.0
        for c in range(6):
            s += minv[r, c] * w[c]
        dxm[6 + r] = s
    return _body_rates(v, a_v, vp, dxm, 0)


@njit(cache=True, inline="always", error_model="numpy")
def body_jerk(xm, dxm, a_v, t_hs_dot, vp, kk, cc):
    """Body jerk ``d a_v / dt`` [m/s^3] from the state derivative and ``dT_hs/dt`` [N m/s] (the
    rigid tyre's drive force rate is ``dT_hs/dt / r_w``, the slip tyre's ``C_kappa dkappa/dt``)."""
    _, df = road_load(xm[13], vp)
    if vp[V_SLIP] > 0.5:
        f_dot = vp[V_CKAPPA] * dxm[S_KAPPA]
    else:
        f_dot = t_hs_dot / vp[V_RW]
    if vp[V_RIGID] > 0.5:
        return (f_dot - df * a_v) / (vp[V_MBODY] + vp[V_MPT])
    dfm = 0.0  # d/dt of the mount force on the powertrain in x: -(K dq + C ddq)_x
    for c in range(6):
        dfm -= kk[0, c] * dxm[c] + cc[0, c] * dxm[6 + c]
    return (f_dot - df * a_v - dfm) / vp[V_MBODY]


@njit(cache=True, error_model="numpy")
def _mount_forces(xm, a_v, m_h, f_shake, vp, mass, kinv, point_stiffness, point_damping, positions, e_crank, e_cyl,
                  arm, forces, total):
    q = np.empty(6)
    qd = np.zeros(6)
    if vp[V_RIGID] > 0.5:
        w = np.zeros(6)
        external_wrench(m_h, f_shake, e_crank, e_cyl, arm, w)
        for r in range(6):
            w[r] = mass[r, 0] * a_v - w[r]  # wrench the body must put on the powertrain
        for r in range(6):
            s = 0.0
            for c in range(6):
                s += kinv[r, c] * w[c]
            q[r] = -s
    else:
        for r in range(6):
            q[r] = xm[r]
            qd[r] = xm[6 + r]
    for k in range(6):
        total[k] = 0.0
    for i in range(3):
        for a in range(3):
            s = 0.0
            for c in range(6):
                s += point_stiffness[i, a, c] * q[c]
            d = 0.0
            for c in range(6):
                d += point_damping[i, a, c] * qd[c]
            forces[i, a] = s + d
        p = positions[i]
        f = forces[i]
        total[0] += f[0]
        total[1] += f[1]
        total[2] += f[2]
        total[3] += p[1] * f[2] - p[2] * f[1]
        total[4] += p[2] * f[0] - p[0] * f[2]
        total[5] += p[0] * f[1] - p[1] * f[0]


@njit(cache=True, error_model="numpy")
def _mount_forces_series(xm, a_v, m_h, f_shake, vp, mass, kinv, point_stiffness, point_damping, positions, e_crank,
                         e_cyl, arm, forces, total):
    for n in range(xm.shape[0]):
        _mount_forces(xm[n], a_v[n], m_h[n], f_shake[n], vp, mass, kinv, point_stiffness, point_damping, positions,
                      e_crank, e_cyl, arm, forces[n], total[n])


def mount_forces_series(xm, a_v, m_h, f_shake, data: MountVehicleData):
    """:func:`mount_forces` for ``n`` samples at once.

    Parameters
    ----------
    xm : (n, 17) mount / body states; a_v, m_h, f_shake : (n,) body acceleration [m/s^2],
        housing moment [N m] and engine shaking force [N] of each sample.

    Returns
    -------
    forces : (n, 3, 3) force of each mount on the body [N]; total : (n, 6) total wrench [N, N m].
    """
    n = xm.shape[0]
    forces = np.empty((n, 3, 3))
    total = np.empty((n, 6))
    f64 = np.float64
    _mount_forces_series(np.ascontiguousarray(xm, dtype=f64), np.ascontiguousarray(a_v, dtype=f64),
                         np.ascontiguousarray(m_h, dtype=f64), np.ascontiguousarray(f_shake, dtype=f64), data.vp,
                         data.mass, data.kinv, data.point_stiffness, data.point_damping, data.positions, data.e_crank,
                         data.e_cyl, data.arm, forces, total)
    return forces, total


def mount_forces(xm, a_v, m_h, f_shake, data: MountVehicleData):
    """Force of each mount on the body (3, 3) [N] and the total wrench on the body (6,).

    In the rigid variant the holding wrench is distributed over the mounts quasi-statically
    (as if the mounts deflected by ``K^-1`` of it).
    """
    forces = np.empty((3, 3))
    total = np.empty(6)
    _mount_forces(np.ascontiguousarray(xm, dtype=np.float64), float(a_v), float(m_h), float(f_shake), data.vp,
                  data.mass, data.kinv, data.point_stiffness, data.point_damping, data.positions, data.e_crank,
                  data.e_cyl, data.arm, forces, total)
    return forces, total
