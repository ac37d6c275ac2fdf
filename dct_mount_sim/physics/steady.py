"""Initial states: vehicle at rest with the engine idling, or steady driving in a gear.

Steady driving: every rotor turns at the speed its ratios give; each spring carries the torque
that flows through it (road load at the half shaft); the engine mean torque balances it; the
mounts are pre-deflected under the steady housing moment ``-T_hs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Config
from .dmf import dmf_spring_torque
from .driveline import N_MODE, DrivelineData
from .engine import mean_torque, pack_engine
from .gears import G_A0, G_GAMMA, G_KMEAN, G_R1, G_R2, G_Z, gear_slot, mesh_stiffness
from .mounts import assemble, crank_axis_vector
from .roots import bracketed_root
from .vehicle import N_MOUNT_STATES, S_KAPPA, S_OMW, road_load

RPM = math.pi / 30.0


@dataclass
class InitialState:
    """Initial states of the subsystems.

    Attributes
    ----------
    theta, omega : (15,) rotor angles [rad] and speeds [rad/s]
    xm : (17,) mount/body states (:data:`~dct_mount_sim.physics.vehicle.N_MOUNT_STATES`)
    mode : (6,) clutch modes (see ``driveline.M_*``)
    slots : (2,) gear-table slots of the odd and even shafts
    gears : (2,) gears held on the odd and even shafts
    throttle : float, throttle that holds the initial state
    idle_throttle : float, throttle that gives zero mean torque at idle
    """

    theta: np.ndarray
    omega: np.ndarray
    xm: np.ndarray
    mode: np.ndarray
    slots: np.ndarray
    gears: tuple
    throttle: float
    idle_throttle: float


def throttle_for_torque(cfg: Config, torque_n_m: float, speed_rad_s: float) -> float:
    """Throttle giving ``torque_n_m`` mean torque at ``speed_rad_s`` (clamped to 0..1)."""
    p, mt, ms, mq = pack_engine(cfg)

    def f(x):
        return mean_torque(x, speed_rad_s, mt, ms, mq) - torque_n_m

    if f(0.0) >= 0.0:
        return 0.0
    if f(1.0) <= 0.0:
        return 1.0
    return bracketed_root(f, 0.0, 1.0, "throttle for the mean torque")


def _dmf_inverse(torque, dd: DrivelineData):
    if torque == 0.0:
        return 0.0
    hi = 1.0
    while abs(dmf_spring_torque(math.copysign(hi, torque), dd.stage_angles, dd.stage_stiffness)) < abs(torque):
        hi *= 2.0
    return bracketed_root(lambda x: dmf_spring_torque(x, dd.stage_angles, dd.stage_stiffness) - torque,
                          -hi, hi, "dual-mass flywheel twist")


def _mesh_twist(force, row, theta_driver_guess):
    k = mesh_stiffness(theta_driver_guess, row[G_Z], row[G_KMEAN], row[G_GAMMA], row[G_A0:])
    return force / k


def initial_state(cfg: Config, dd: DrivelineData) -> InitialState:
    """Initial state of the scenario's ``initial`` section."""
    ic = cfg.scenario.initial
    rw = cfg.vehicle.wheel_radius_m
    slots = np.array([gear_slot(0, ic.odd_gear), gear_slot(1, ic.even_gear)], dtype=np.int64)
    theta = np.zeros(15)
    omega = np.zeros(15)
    xm = np.zeros(N_MOUNT_STATES)
    mode = np.zeros(N_MODE)
    mode[2:4] = 1.0
    idle = cfg.engine.idle_speed_rpm * RPM
    idle_thr = throttle_for_torque(cfg, 0.0, idle)
    if ic.kind == "rest":
        omega[:4] = ic.engine_speed_rpm * RPM
        mode[4:6] = omega[3]
        return InitialState(theta, omega, xm, mode, slots, (ic.odd_gear, ic.even_gear), idle_thr, idle_thr)
    if ic.kind != "steady":
        raise ValueError(f"initial.kind: expected 'rest' or 'steady', got '{ic.kind}'")
    v0 = ic.vehicle_speed_m_per_s
    act = ic.active_clutch
    if act not in (1, 2):
        raise ValueError("initial.active_clutch: must be 1 or 2 for a steady start")
    f_load, _ = road_load(v0, _vp(cfg))
    t_hs = f_load * rw
    w_w = v0 / rw
    v = cfg.vehicle
    if v.tyre_model == "slip":
        # steady slip: the tyre force carries the road load, F_x = C_kappa kappa, and the wheel
        # turns faster than it rolls, omega_w r_w = v + sqrt(v^2 + v_min^2) kappa
        kappa = f_load / v.tyre_slip_stiffness_n
        xm[S_KAPPA] = kappa
        w_w = (v0 + math.sqrt(v0 * v0 + v.tyre_slip_min_speed_m_per_s**2) * kappa) / rw
    d = cfg.driveline
    gt, fd = dd.gear_table, dd.fd_table
    # output side (hub -> ring)
    xm[13] = v0
    xm[S_OMW] = w_w
    omega[12:15] = w_w
    psi0 = 0.0
    if cfg.mount_mode != "rigid":
        w = np.zeros(6)
        w[3:] = -t_hs * crank_axis_vector(cfg)
        xm[:6] = np.linalg.solve(assemble(cfg).stiffness, w)
        psi0 = float(xm[3:6] @ crank_axis_vector(cfg))
    # half-shaft twist = hub - wheel + housing rotation (wheel angle 0)
    theta[14] = t_hs / d.k10_n_m_per_rad - psi0
    theta[13] = theta[14] + t_hs / d.k9_n_m_per_rad
    theta[12] = theta[13] + t_hs / d.k8_n_m_per_rad
    for path in (0, 1):
        fd_row = fd[path]
        g_row = gt[path, slots[path]]
        pin, cs, gear, disc = (7, 6, 5, 4) if path == 0 else (11, 10, 9, 8)
        k_shaft = d.k6_n_m_per_rad if path == 0 else d.k7_n_m_per_rad
        k_in = d.k4_n_m_per_rad if path == 0 else d.k5_n_m_per_rad
        carries = (path + 1) == act
        t_ring = t_hs if carries else 0.0
        w_pin = fd_row[G_R2] * w_w / fd_row[G_R1]
        omega[pin] = omega[cs] = w_pin
        f_fd = t_ring / fd_row[G_R2]
        # mesh deflection with the stiffness at the solved angle (fixed point)
        th_pin = fd_row[G_R2] * theta[12] / fd_row[G_R1]
        for _ in range(5):
            th_pin = (_mesh_twist(f_fd, fd_row, th_pin) + fd_row[G_R2] * theta[12]) / fd_row[G_R1]
        theta[pin] = th_pin
        t_cs = f_fd * fd_row[G_R1]
        theta[cs] = theta[pin] + t_cs / k_shaft
        if g_row[5] == 0.0:
            continue
        w_gear = g_row[G_R2] * w_pin / g_row[G_R1]
        omega[gear] = omega[disc] = w_gear
        f_g = t_cs / g_row[G_R2]
        th_g = g_row[G_R2] * theta[cs] / g_row[G_R1]
        for _ in range(5):
            th_g = (_mesh_twist(f_g, g_row, th_g) + g_row[G_R2] * theta[cs]) / g_row[G_R1]
        theta[gear] = th_g
        t_in = f_g * g_row[G_R1]
        theta[disc] = theta[gear] + t_in / k_in
        if carries:
            t_engine = t_in
            omega[:4] = w_gear
            theta[3] = theta[disc]
            theta[2] = theta[3] + t_engine / d.k3_n_m_per_rad
            theta[1] = theta[2] + _dmf_inverse(t_engine, dd)
            theta[0] = theta[1] + t_engine / d.k1_n_m_per_rad
    mode[act - 1] = 1.0
    for c in range(2):
        mode[4 + c] = omega[3] - omega[4 if c == 0 else 8]
        if abs(mode[4 + c]) > 0:
            mode[2 + c] = 1.0 if mode[4 + c] > 0 else -1.0
    thr = throttle_for_torque(cfg, t_engine, omega[0])
    return InitialState(theta, omega, xm, mode, slots, (ic.odd_gear, ic.even_gear), thr, idle_thr)


def _vp(cfg):
    from .vehicle import MountVehicleData

    return MountVehicleData(cfg).vp
