"""Compiled fixed-step kernels: the composed right-hand side and RK4 windows.

Wiring lives here (which subsystem output feeds which input); the subsystem dynamics live in
:mod:`dct_mount_sim.physics`; the step loop (controller, commands, outputs) in
:mod:`dct_mount_sim.solvers.monolithic` and :mod:`dct_mount_sim.cosim.units`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.clutch import static_capacity
from ..physics.driveline import (
    D_C10,
    D_CL_N,
    D_CL_R,
    D_K10,
    D_LOCK_TOL,
    D_MU_S,
    M_DIR1,
    M_LOCK1,
    M_SLIP1,
    driveline_accel,
    update_clutch_modes,
)
from ..physics.engine import engine_torque, shaking_force
from ..physics.vehicle import V_RW, body_jerk, mount_vehicle_deriv

NX = 44  # 15 angles, 15 speeds, 14 mount/body states


@njit(cache=True, error_model="numpy")
def full_rhs(x, throttle, fn1, fn2, slot1, slot2, mode,
             ep, mthr, mspd, mtq,
             dp, springs, st_a, st_k, inertia, sign, gt, fd,
             vp, minv, kk, cc, e_crank, e_cyl, arm,
             tau, w, dx, out):
    """Monolithic derivative ``dx`` (44,). ``out`` gets
    (a_v, t_hs, m_h, t_c1, t_c2, t_e, f_shake, alpha_hub)."""
    th = x[0:15]
    om = x[15:30]
    xm = x[30:44]
    t_e = engine_torque(th[0], om[0], throttle, ep, mthr, mspd, mtq)
    rw = vp[V_RW]
    # wheel relative to the housing: the half shaft twists by hub - wheel + housing rotation
    psi = xm[3] * e_crank[0] + xm[4] * e_crank[1] + xm[5] * e_crank[2]
    psi_d = xm[9] * e_crank[0] + xm[10] * e_crank[1] + xm[11] * e_crank[2]
    th_w = xm[12] / rw - psi
    om_w = xm[13] / rw - psi_d
    alpha = dx[15:30]
    t_hs, m_h, t1, t2 = driveline_accel(th, om, t_e, th_w, om_w, fn1, fn2, slot1, slot2, mode,
                                        dp, springs, st_a, st_k, inertia, sign, gt, fd, tau, alpha)
    for i in range(15):
        dx[i] = om[i]
    f_s = shaking_force(th[0], om[0], ep)
    a_v = mount_vehicle_deriv(xm, t_hs, m_h, f_s, vp, minv, kk, cc, e_crank, e_cyl, arm, w, dx[30:44])
    out[0] = a_v
    out[1] = t_hs
    out[2] = m_h
    out[3] = t1
    out[4] = t2
    out[5] = t_e
    out[6] = f_s
    out[7] = alpha[14]


@njit(cache=True, error_model="numpy")
def clutch_mode_check(x, t_e, th_w, om_w, fn1, fn2, slot1, slot2, mode, tc1, tc2,
                      dp, springs, st_a, st_k, inertia, gt, fd, tau):
    """After a step: cheap test whether a clutch may change mode; full update only then.

    ``x`` starts with the 15 rotor angles and 15 speeds; ``tc1, tc2`` are the clutch torques
    of the last stage evaluation; ``t_e`` the engine torque and ``th_w, om_w`` the wheel
    angle and speed at the end of the step.
    """
    need = False
    for c in range(2):
        disc = 4 if c == 0 else 8
        fn = fn1 if c == 0 else fn2
        tc = tc1 if c == 0 else tc2
        cap = static_capacity(fn, dp[D_CL_N], dp[D_CL_R], dp[D_MU_S])
        slip = x[15 + 3] - x[15 + disc]
        if mode[M_LOCK1 + c] > 0.5:
            if abs(tc) > cap * 0.999:
                need = True
        elif cap > 0.0 and (slip * mode[M_SLIP1 + c] <= 0.0 or abs(slip) < dp[D_LOCK_TOL]):
            need = True
    if need:
        update_clutch_modes(x[0:15], x[15:30], t_e, th_w, om_w, fn1, fn2, slot1, slot2, mode,
                            dp, springs, st_a, st_k, inertia, gt, fd, tau)
    else:
        for c in range(2):
            disc = 4 if c == 0 else 8
            slip = x[15 + 3] - x[15 + disc]
            mode[M_SLIP1 + c] = slip
            if mode[M_LOCK1 + c] < 0.5 and abs(slip) > dp[D_LOCK_TOL]:
                mode[M_DIR1 + c] = 1.0 if slip > 0.0 else -1.0


@njit(cache=True, error_model="numpy")
def advance_monolithic(x, n_sub, h, throttle, fn1, fn2, slot1, slot2, mode,
                       ep, mthr, mspd, mtq,
                       dp, springs, st_a, st_k, inertia, sign, gt, fd,
                       vp, minv, kk, cc, e_crank, e_cyl, arm, out):
    """Integrate the coupled model ``n_sub`` RK4 steps of ``h`` [s] with inputs held.

    On return ``out`` (10,) holds, at the end state: a_v, t_hs, m_h, t_c1, t_c2, t_e, f_shake,
    alpha_hub, jerk, dT_hs/dt. Returns False if the state went non-finite.
    """
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    tau = np.empty(15)
    w = np.empty(6)
    for _ in range(n_sub):
        full_rhs(x, throttle, fn1, fn2, slot1, slot2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                 inertia, sign, gt, fd, vp, minv, kk, cc, e_crank, e_cyl, arm, tau, w, k1, out)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k1[i]
        full_rhs(xt, throttle, fn1, fn2, slot1, slot2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                 inertia, sign, gt, fd, vp, minv, kk, cc, e_crank, e_cyl, arm, tau, w, k2, out)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k2[i]
        full_rhs(xt, throttle, fn1, fn2, slot1, slot2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                 inertia, sign, gt, fd, vp, minv, kk, cc, e_crank, e_cyl, arm, tau, w, k3, out)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        full_rhs(xt, throttle, fn1, fn2, slot1, slot2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                 inertia, sign, gt, fd, vp, minv, kk, cc, e_crank, e_cyl, arm, tau, w, k4, out)
        for i in range(n):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        t_e = engine_torque(x[0], x[15], throttle, ep, mthr, mspd, mtq)
        psi = x[33] * e_crank[0] + x[34] * e_crank[1] + x[35] * e_crank[2]
        psi_d = x[39] * e_crank[0] + x[40] * e_crank[1] + x[41] * e_crank[2]
        clutch_mode_check(x, t_e, x[42] / vp[V_RW] - psi, x[43] / vp[V_RW] - psi_d, fn1, fn2, slot1, slot2, mode,
                          out[3], out[4], dp, springs, st_a, st_k, inertia, gt, fd, tau)
    # outputs at the end state
    full_rhs(x, throttle, fn1, fn2, slot1, slot2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
             inertia, sign, gt, fd, vp, minv, kk, cc, e_crank, e_cyl, arm, tau, w, k1, out)
    rw = vp[V_RW]
    a_v = out[0]
    psi_d = x[39] * e_crank[0] + x[40] * e_crank[1] + x[41] * e_crank[2]
    psi_dd = k1[39] * e_crank[0] + k1[40] * e_crank[1] + k1[41] * e_crank[2]
    t_hs_dot = dp[D_K10] * (x[15 + 14] - x[43] / rw + psi_d) + dp[D_C10] * (out[7] - a_v / rw + psi_dd)
    out[8] = body_jerk(x[30:44], k1[30:44], a_v, t_hs_dot, vp, kk, cc)
    out[9] = t_hs_dot
    for i in range(n):
        if not np.isfinite(x[i]):
            return False
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _wave(wave, off, n_w, t_rel, h_comm):
    """Linear interpolation of samples ``wave[off:off + n_w]`` spread over [0, h_comm]."""
    u = t_rel / h_comm * (n_w - 1)
    if u <= 0.0:
        return wave[off]
    i = int(u)
    if i >= n_w - 1:
        return wave[off + n_w - 1]
    f = u - i
    return (1.0 - f) * wave[off + i] + f * wave[off + i + 1]


@njit(cache=True, error_model="numpy")
def driveline_rhs(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode,
                  dp, springs, st_a, st_k, inertia, sign, gt, fd, rw, tau, dx, out):
    """Driveline-alone derivative (30,) with the engine torque from its waveform and the wheel
    from its extrapolation ``wheel = (t_offset, angle, speed, accel)``, all relative to the
    powertrain housing (wheel minus housing rotation about the crank axis). ``out`` gets
    (t_hs, m_h, t_c1, t_c2, t_e, alpha_hub, om_w, a_w)."""
    t_e = _wave(torque_wave, 0, n_w, t_rel, h_comm)
    tw = t_rel + wheel[0]
    th_w = wheel[1] + wheel[2] * tw + 0.5 * wheel[3] * tw * tw
    om_w = wheel[2] + wheel[3] * tw
    alpha = dx[15:30]
    t_hs, m_h, t1, t2 = driveline_accel(xd[0:15], xd[15:30], t_e, th_w, om_w, fn1, fn2, slot1, slot2, mode,
                                        dp, springs, st_a, st_k, inertia, sign, gt, fd, tau, alpha)
    for i in range(15):
        dx[i] = xd[15 + i]
    out[0] = t_hs
    out[1] = m_h
    out[2] = t1
    out[3] = t2
    out[4] = t_e
    out[5] = alpha[14]
    out[6] = om_w
    out[7] = wheel[3]
    out[8] = alpha[0]
    return th_w


@njit(cache=True, error_model="numpy")
def advance_driveline(xd, n_sub, h, h_comm, torque_wave, n_w, wheel, fn1, fn2, slot1, slot2, mode,
                      dp, springs, st_a, st_k, inertia, sign, gt, fd, rw, reaction_wave, out):
    """Integrate the driveline over one window of ``n_sub`` RK4 steps.

    ``reaction_wave`` (4 n_w,) receives the hub angle, speed, acceleration and the housing moment
    at the ``n_w`` equally spaced instants of the window (first = window start). ``out`` (9,)
    ends with the end-state values (t_hs, m_h, t_c1, t_c2, t_e, alpha_hub, om_w, a_w, alpha_crank).
    Returns False if the state went non-finite.
    """
    n = 30
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    tau = np.empty(15)
    every = n_sub // (n_w - 1)
    t = 0.0
    for s in range(n_sub + 1):
        driveline_rhs(xd, t, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode, dp, springs, st_a,
                      st_k, inertia, sign, gt, fd, rw, tau, k1, out)
        if s % every == 0:
            j = s // every
            reaction_wave[j] = xd[14]
            reaction_wave[n_w + j] = xd[15 + 14]
            reaction_wave[2 * n_w + j] = out[5]
            reaction_wave[3 * n_w + j] = out[1]
        if s == n_sub:
            break
        for i in range(n):
            xt[i] = xd[i] + 0.5 * h * k1[i]
        driveline_rhs(xt, t + 0.5 * h, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode, dp, springs,
                      st_a, st_k, inertia, sign, gt, fd, rw, tau, k2, out)
        for i in range(n):
            xt[i] = xd[i] + 0.5 * h * k2[i]
        driveline_rhs(xt, t + 0.5 * h, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode, dp, springs,
                      st_a, st_k, inertia, sign, gt, fd, rw, tau, k3, out)
        for i in range(n):
            xt[i] = xd[i] + h * k3[i]
        th_w = driveline_rhs(xt, t + h, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode, dp,
                             springs, st_a, st_k, inertia, sign, gt, fd, rw, tau, k4, out)
        for i in range(n):
            xd[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        t += h
        clutch_mode_check(xd, out[4], th_w, out[6], fn1, fn2, slot1, slot2, mode, out[2], out[3],
                          dp, springs, st_a, st_k, inertia, gt, fd, tau)
    for i in range(n):
        if not np.isfinite(xd[i]):
            return False
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _half_shaft_from_hub(xm, t, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank):
    """Half-shaft torque [N m] from the hub waveform and the body/housing state.

    The cut at the half shaft is a compliant joint: the mount unit evaluates the spring with
    the hub motion it receives (interpolated) and its own wheel and housing rotation."""
    th_h = _wave(reaction_wave, 0, n_w, t, h_comm)
    om_h = _wave(reaction_wave, n_w, n_w, t, h_comm)
    psi = xm[3] * e_crank[0] + xm[4] * e_crank[1] + xm[5] * e_crank[2]
    psi_d = xm[9] * e_crank[0] + xm[10] * e_crank[1] + xm[11] * e_crank[2]
    return k10 * (th_h - xm[12] / rw + psi) + c10 * (om_h - xm[13] / rw + psi_d)


@njit(cache=True, error_model="numpy")
def advance_mount(xm, n_sub, h, h_comm, reaction_wave, shake_wave, n_w, k10, c10,
                  vp, minv, kk, cc, e_crank, e_cyl, arm, out):
    """Integrate the powertrain-on-mounts and body over one window with interpolated inputs.

    ``reaction_wave`` (4 n_w,): hub angle [rad], speed [rad/s], acceleration [rad/s^2] and the
    housing moment [N m] at ``n_w`` instants of the window. ``out`` (4,) receives at the window
    end: a_v, jerk, t_hs, m_h. Returns False if non-finite.
    """
    n = 14
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    w = np.empty(6)
    rw = vp[V_RW]
    t = 0.0
    for _ in range(n_sub):
        t_hs = _half_shaft_from_hub(xm, t, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank)
        mount_vehicle_deriv(xm, t_hs, _wave(reaction_wave, 3 * n_w, n_w, t, h_comm),
                            _wave(shake_wave, 0, n_w, t, h_comm), vp, minv, kk, cc, e_crank, e_cyl, arm, w, k1)
        th = t + 0.5 * h
        m_h = _wave(reaction_wave, 3 * n_w, n_w, th, h_comm)
        f_s = _wave(shake_wave, 0, n_w, th, h_comm)
        for i in range(n):
            xt[i] = xm[i] + 0.5 * h * k1[i]
        t_hs = _half_shaft_from_hub(xt, th, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank)
        mount_vehicle_deriv(xt, t_hs, m_h, f_s, vp, minv, kk, cc, e_crank, e_cyl, arm, w, k2)
        for i in range(n):
            xt[i] = xm[i] + 0.5 * h * k2[i]
        t_hs = _half_shaft_from_hub(xt, th, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank)
        mount_vehicle_deriv(xt, t_hs, m_h, f_s, vp, minv, kk, cc, e_crank, e_cyl, arm, w, k3)
        for i in range(n):
            xt[i] = xm[i] + h * k3[i]
        t_hs = _half_shaft_from_hub(xt, t + h, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank)
        mount_vehicle_deriv(xt, t_hs, _wave(reaction_wave, 3 * n_w, n_w, t + h, h_comm),
                            _wave(shake_wave, 0, n_w, t + h, h_comm), vp, minv, kk, cc, e_crank, e_cyl, arm, w, k4)
        for i in range(n):
            xm[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        t += h
    t_hs = _half_shaft_from_hub(xm, h_comm, reaction_wave, n_w, h_comm, k10, c10, rw, e_crank)
    m_h = reaction_wave[4 * n_w - 1]
    a_v = mount_vehicle_deriv(xm, t_hs, m_h, shake_wave[n_w - 1], vp, minv, kk, cc, e_crank, e_cyl, arm, w, k1)
    psi_d = xm[9] * e_crank[0] + xm[10] * e_crank[1] + xm[11] * e_crank[2]
    psi_dd = k1[9] * e_crank[0] + k1[10] * e_crank[1] + k1[11] * e_crank[2]
    t_hs_dot = (k10 * (reaction_wave[2 * n_w - 1] - xm[13] / rw + psi_d)
                + c10 * (reaction_wave[3 * n_w - 1] - a_v / rw + psi_dd))
    out[0] = a_v
    out[1] = body_jerk(xm, k1, a_v, t_hs_dot, vp, kk, cc)
    out[2] = t_hs
    out[3] = m_h
    for i in range(n):
        if not np.isfinite(xm[i]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def engine_waveform(t_rel0, n_w, h_comm, crank, throttle, ep, mthr, mspd, mtq, torque_out, shake_out):
    """Engine torque and shaking force at ``n_w`` instants ``t_rel0 + k h_comm / (n_w - 1)``
    after the crank sample ``crank = (angle, speed, accel)``, from its quadratic prediction."""
    for k in range(n_w):
        tau = t_rel0 + k * h_comm / (n_w - 1)
        th = crank[0] + crank[1] * tau + 0.5 * crank[2] * tau * tau
        om = crank[1] + crank[2] * tau
        torque_out[k] = engine_torque(th, om, throttle, ep, mthr, mspd, mtq)
        shake_out[k] = shaking_force(th, om, ep)
