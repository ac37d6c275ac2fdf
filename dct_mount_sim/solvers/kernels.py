"""Compiled fixed-step kernels: the composed right-hand side and RK4 windows.

Wiring lives here (which subsystem output feeds which input); the subsystem dynamics live in
:mod:`dct_mount_sim.physics`; the step loop (controller, commands, outputs) in
:mod:`dct_mount_sim.solvers.monolithic` and :mod:`dct_mount_sim.cosim.units`.

Structure (docs/solver.md, "Solver step and speed"):

* The public kernels (``advance_monolithic``, ``advance_driveline``, ``advance_mount``,
  ``full_rhs``, ``driveline_rhs``) keep their signatures. They allocate the scratch arrays
  and set up what is constant over a window (active mesh rows, reciprocal inertias, folded
  engine harmonics, mount matrices premultiplied by ``M^-1``), then call a window loop
  compiled with ``_nrt=False``: no allocation and, above all, no reference counting inside
  (numba reference-counts every array view and every array argument of an inlined helper,
  which costs more than the physics: docs/solver.md, "Speed").
* A window loop inlines its stage right-hand side once, in a loop over the four RK4 stages
  whose trip count is an argument (so LLVM keeps a single copy). Everything rare (clutch
  events, outputs at the window end) calls separately compiled functions instead: inlining
  is what makes numba compile slowly.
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
    M_PSD1,
    M_SLIP1,
    active_meshes,
    chain_dynamics,
    update_clutch_modes_mt,
)
from ..physics.engine import MAX_FOLDED_ORDER, _bracket, engine_torque_and_shake, fold_harmonics
from ..physics.vehicle import (
    N_MM_COLS,
    N_MOUNT_STATES,
    V_RW,
    V_SLIP,
    body_jerk,
    mount_precompute,
    mount_vehicle_fast,
    wheel_motion,
)

N_DL = 30  # driveline states (angles, speeds)
N_MV = N_MOUNT_STATES  # mount / body states (17: powertrain 12, body 2, wheel 2, tyre slip 1)
NX = N_DL + N_MV  # 47
N_STAGES = 4  # RK4
# the driveline kernels' ``wheel`` tuple: time offset [s], wheel angle [rad], speed [rad/s] and
# acceleration [rad/s^2] relative to the housing, then the frame term's housing acceleration about
# the crank axis, psi_dd = wheel[4] + wheel[7] t + wheel[8] t^2 + wheel[6] (M_h - wheel[5])
# [rad/s^2]: its value at t = 0 for the housing moment wheel[5] [N m], the compliance
# g = e^T J^-1 e [1/(kg m^2)] that makes the housing follow the moment within the window, and the
# rate [rad/s^3] and curvature [rad/s^4] of the rest (mount and shaking forces)
WHEEL_LEN = 9
# the driveline kernels' ``torque_wave`` (the engine unit's ``torque_waveform`` port): the engine
# torque [N m] at n_w instants over the window, evaluated on the engine's prediction of the crank
# motion (angle theta_c + omega_c (t - t_c), speed omega_c), then its partial derivatives by the
# crank speed [N m s/rad] and by the crank angle [N m/rad] at the same instants, then the
# prediction's reference: window start minus t_c [s], theta_c [rad], omega_c [rad/s]. The
# driveline corrects the torque to its own crank motion to first order (docs/cosim.md).
TORQUE_REF_LEN = 3


def torque_wave_len(n_w: int) -> int:
    """Length of the ``torque_wave`` vector for ``n_w`` samples (three waveforms and the reference)."""
    return 3 * int(n_w) + TORQUE_REF_LEN



# --- stage right-hand sides (inlined once per window loop) ---------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _coupled_rhs(x, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k, inertia, inv_i,
                 sign, mt, tq, vp, e_crank, mm, dx, do):
    """Monolithic derivative of ``x`` (NX,) into ``dx[do:do + NX]``; ``tq`` (15,) is scratch.

    Returns (a_v, t_hs, m_h, t_c1, t_c2, t_e, f_shake, alpha_hub).
    """
    t_e, f_s = engine_torque_and_shake(x[0], x[15], thr_i, thr_a, ep, hc, kmax, mspd, mtq)
    th_w, om_w = _wheel_rel_housing(x, vp, e_crank)
    t_hs, m_h, t1, t2 = chain_dynamics(x, 0, x, 15, t_e, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k,
                                       inertia, sign, mt, tq)
    a_v = mount_vehicle_fast(x, 30, t_hs, m_h, f_s, vp, mm, dx, do + 30)
    # frame term: the rotor angles are relative to the housing, whose angular acceleration about
    # the crank axis is psi_dd; I_j (d(omega_j)/dt + s_j psi_dd) = tau_j (docs/model.md)
    psi_dd = dx[do + 39] * e_crank[0] + dx[do + 40] * e_crank[1] + dx[do + 41] * e_crank[2]
    for i in range(15):
        dx[do + i] = x[15 + i]
        dx[do + 15 + i] = tq[i] * inv_i[i] - sign[i] * psi_dd
    return a_v, t_hs, m_h, t1, t2, t_e, f_s, tq[14] * inv_i[14] - psi_dd


@njit(cache=True, inline="always", error_model="numpy")
def _housing_rotation(x, o, e_crank):
    """Housing rotation about the crank axis [rad] and its rate [rad/s] from the mount states
    ``x[o:o + 17]`` (or their derivative: rate and acceleration)."""
    psi = x[o + 3] * e_crank[0] + x[o + 4] * e_crank[1] + x[o + 5] * e_crank[2]
    psi_d = x[o + 9] * e_crank[0] + x[o + 10] * e_crank[1] + x[o + 11] * e_crank[2]
    return psi, psi_d


@njit(cache=True, inline="always", error_model="numpy")
def _wheel_rel_housing(x, vp, e_crank):
    """Wheel angle and speed relative to the housing from the monolithic state ``x`` (NX,): the
    half shaft twists by hub - wheel + housing rotation (the slip tyre's wheel states, or the
    rigid tyre's ``X_v / r_w``)."""
    psi, psi_d = _housing_rotation(x, 30, e_crank)
    if vp[V_SLIP] > 0.5:
        return x[44] - psi, x[45] - psi_d
    rw = vp[V_RW]
    return x[42] / rw - psi, x[43] / rw - psi_d


@njit(cache=True, inline="always", error_model="numpy")
def _jerk(x, dx, o, a_v, om_hub, alpha_hub, k10, c10, vp, kk, cc, e_crank):
    """Body jerk [m/s^3] and half-shaft torque rate ``dT_hs/dt`` [N m/s] at the mount states
    ``x[o:o + 17]`` with their derivative ``dx[o:o + 17]`` and the body acceleration ``a_v``,
    from the hub speed [rad/s] and acceleration [rad/s^2] (the window-end outputs of the
    monolithic and the mount kernels)."""
    _, psi_d = _housing_rotation(x, o, e_crank)
    _, psi_dd = _housing_rotation(dx, o, e_crank)
    _, om_w, a_w = wheel_motion(x, o, dx, o, a_v, vp)
    t_hs_dot = k10 * (om_hub - om_w + psi_d) + c10 * (alpha_hub - a_w + psi_dd)
    return body_jerk(x[o:o + N_MV], dx[o:o + N_MV], a_v, t_hs_dot, vp, kk, cc), t_hs_dot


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


@njit(cache=True, inline="always", error_model="numpy")
def _engine_torque_at(xd, t_rel, torque_wave, n_w, h_comm):
    """Engine torque [N m] at ``t_rel`` in the window on the driveline's own crank state ``xd[0]``
    (angle), ``xd[15]`` (speed): the waveform value, evaluated on the engine's predicted crank
    motion, plus its speed and angle derivatives times the departure of the crank from that
    prediction (layout: :data:`TORQUE_REF_LEN`, :func:`torque_wave_len`)."""
    r0 = 3 * n_w
    om_c = torque_wave[r0 + 2]
    d_om = xd[15] - om_c
    d_th = xd[0] - (torque_wave[r0 + 1] + om_c * (t_rel + torque_wave[r0]))
    return (_wave(torque_wave, 0, n_w, t_rel, h_comm) + _wave(torque_wave, n_w, n_w, t_rel, h_comm) * d_om
            + _wave(torque_wave, 2 * n_w, n_w, t_rel, h_comm) * d_th)


@njit(cache=True, inline="always", error_model="numpy")
def _driveline_stage(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                     inertia, inv_i, sign, mt, tq, dx, do):
    """Driveline-alone derivative of ``xd`` (30,) into ``dx[do:do + 30]``: engine torque from its
    waveform, the wheel from its extrapolation ``wheel = (t_offset, angle, speed, accel, ...)``
    and the housing's angular acceleration about the crank axis (the frame term) from
    ``psi_dd = wheel[4] + wheel[7] t + wheel[8] t^2 + wheel[6] (M_h - wheel[5])``
    (:data:`WHEEL_LEN` entries; docs/cosim.md).

    Returns (t_hs, m_h, t_c1, t_c2, t_e, alpha_hub, om_w, a_w, alpha_crank, th_w).
    """
    t_e = _engine_torque_at(xd, t_rel, torque_wave, n_w, h_comm)
    tw = t_rel + wheel[0]
    th_w = wheel[1] + wheel[2] * tw + 0.5 * wheel[3] * tw * tw
    om_w = wheel[2] + wheel[3] * tw
    t_hs, m_h, t1, t2 = chain_dynamics(xd, 0, xd, 15, t_e, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k,
                                       inertia, sign, mt, tq)
    psi_dd = wheel[4] + (wheel[7] + wheel[8] * tw) * tw + wheel[6] * (m_h - wheel[5])
    for i in range(15):
        dx[do + i] = xd[15 + i]
        dx[do + 15 + i] = tq[i] * inv_i[i] - sign[i] * psi_dd
    return (t_hs, m_h, t1, t2, t_e, tq[14] * inv_i[14] - psi_dd, om_w, wheel[3], tq[0] * inv_i[0] - psi_dd,
            th_w)


@njit(cache=True, error_model="numpy", _nrt=False)
def _coupled_rhs_nc(x, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k, inertia, inv_i,
                    sign, mt, tq, vp, e_crank, mm, dx, do):
    """:func:`_coupled_rhs` compiled once as a function, for every use outside a stage loop."""
    return _coupled_rhs(x, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k, inertia,
                        inv_i, sign, mt, tq, vp, e_crank, mm, dx, do)


@njit(cache=True, error_model="numpy", _nrt=False)
def _driveline_stage_nc(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                        inertia, inv_i, sign, mt, tq, dx, do):
    """:func:`_driveline_stage` compiled once as a function (see :func:`_coupled_rhs_nc`)."""
    return _driveline_stage(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                            inertia, inv_i, sign, mt, tq, dx, do)


@njit(cache=True, error_model="numpy", _nrt=False)
def _engine_torque_nc(theta, omega, thr_i, thr_a, ep, hc, kmax, mspd, mtq):
    """Engine torque alone (:func:`engine_torque_and_shake`), for the clutch-mode updates."""
    t_e, _ = engine_torque_and_shake(theta, omega, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
    return t_e


# --- clutch modes after a step -------------------------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _mode_change_possible(x, fn1, fn2, mode, tc1, tc2, dp):
    """Cheap test whether a clutch may change mode after a step (``x`` starts with the 15 angles
    and 15 speeds; ``tc1, tc2`` the clutch torques of the last stage evaluation)."""
    need = False
    for c in range(2):
        disc = 4 if c == 0 else 8
        fn = fn1 if c == 0 else fn2
        tc = tc1 if c == 0 else tc2
        cap = static_capacity(fn, dp[D_CL_N], dp[D_CL_R], dp[D_MU_S])
        slip = x[15 + 3] - x[15 + disc]
        if mode[M_LOCK1 + c] > 0.5:
            if abs(tc) > cap * 0.999 or mode[M_PSD1 + c] > 0.0:
                need = True
        elif cap > 0.0 and (slip * mode[M_SLIP1 + c] <= 0.0 or abs(slip) < dp[D_LOCK_TOL]):
            need = True
    return need


@njit(cache=True, inline="always", error_model="numpy")
def _track_slip(x, mode, dp):
    """No mode change: record the slips (and friction directions of slipping clutches)."""
    for c in range(2):
        disc = 4 if c == 0 else 8
        slip = x[15 + 3] - x[15 + disc]
        mode[M_SLIP1 + c] = slip
        d = mode[M_DIR1 + c]
        if mode[M_LOCK1 + c] < 0.5 and abs(slip) > dp[D_LOCK_TOL]:
            d = 1.0 if slip > 0.0 else -1.0
        mode[M_DIR1 + c] = d


@njit(cache=True, error_model="numpy", _nrt=False)
def _update_modes(x, t_e, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k, inertia, mt, tau, h):
    """The full hybrid update (:func:`~dct_mount_sim.physics.driveline.update_clutch_modes_mt`) at the state ``x``.

    numba caches this file's functions by this file's stamp only: after a change of the inlined
    physics (``physics/driveline.py``, ``physics/gears.py``), clear the cache (``*.nbi``/``*.nbc``
    in ``__pycache__``) or change this file."""
    update_clutch_modes_mt(x[0:15], x[15:30], t_e, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k, inertia,
                           mt, tau, h)


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_stage_state(x, k, st, n, h, xt):
    """State ``xt[:n]`` at which RK4 stage ``st`` (0-3) is evaluated, from ``x`` and the stage
    derivatives ``k`` stored stage after stage (``k[(st - 1) n:st n]`` the previous one);
    returns the stage's time offset [s] (0, h/2, h/2, h)."""
    if st == 0:
        for i in range(n):
            xt[i] = x[i]
        return 0.0
    c = 0.5 * h if st < 3 else h
    o = (st - 1) * n
    for i in range(n):
        xt[i] = x[i] + c * k[o + i]
    return c


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_update(x, k, n, h):
    """RK4 step ``x[:n] += h/6 (k1 + 2 k2 + 2 k3 + k4)`` from the stage derivatives ``k``."""
    sixth = h / 6.0
    for i in range(n):
        x[i] += sixth * (k[i] + 2.0 * k[n + i] + 2.0 * k[2 * n + i] + k[3 * n + i])


# --- per-call setup (allocating; the window loops allocate nothing) ------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _driveline_setup(gt, fd, slot1, slot2, inertia):
    """Active mesh rows (4, G_A0 + L), reciprocal inertias (15,) and a scratch (15,)."""
    mt = np.empty((4, gt.shape[2]))
    active_meshes(gt, fd, slot1, slot2, mt)
    inv_i = np.empty(15)
    for i in range(15):
        inv_i[i] = 1.0 / inertia[i]
    return mt, inv_i, np.empty(15)


@njit(cache=True, inline="always", error_model="numpy")
def _engine_setup(ep):
    """Harmonic coefficients per order (:func:`fold_harmonics`) and the highest order."""
    hc = np.empty((MAX_FOLDED_ORDER + 1, 2))
    kmax = fold_harmonics(ep, hc)
    return hc, kmax


@njit(cache=True, inline="always", error_model="numpy")
def _mount_setup(minv, kk, cc, e_crank, e_cyl, arm):
    """Premultiplied mount matrices (:func:`mount_precompute`)."""
    mm = np.empty((7, N_MM_COLS))
    mount_precompute(minv, kk, cc, e_crank, e_cyl, arm, mm)
    return mm


@njit(cache=True, inline="always", error_model="numpy")
def _store8(r, out):
    out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7] = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]


@njit(cache=True, inline="always", error_model="numpy")
def _store9(r, out):
    out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8] = (r[0], r[1], r[2], r[3], r[4], r[5], r[6],
                                                                              r[7], r[8])


# --- monolithic ----------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def full_rhs(x, throttle, fn1, fn2, slot1, slot2, mode,
             ep, mthr, mspd, mtq,
             dp, springs, st_a, st_k, inertia, sign, gt, fd,
             vp, minv, kk, cc, e_crank, e_cyl, arm,
             tau, w, dx, out):
    """Monolithic derivative ``dx`` (NX,), the same as one stage of :func:`advance_monolithic`.
    ``out`` gets (a_v, t_hs, m_h, t_c1, t_c2, t_e, f_shake, alpha_hub). ``tau`` (15,) and
    ``w`` (6,) are not used (kept for the signature)."""
    mt, inv_i, tq = _driveline_setup(gt, fd, slot1, slot2, inertia)
    hc, kmax = _engine_setup(ep)
    mm = _mount_setup(minv, kk, cc, e_crank, e_cyl, arm)
    thr_i, thr_a = _bracket(mthr, throttle)
    r = _coupled_rhs_nc(x, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k, inertia,
                        inv_i, sign, mt, tq, vp, e_crank, mm, dx, np.int64(0))
    _store8(r, out)


@njit(cache=True, error_model="numpy")
def advance_monolithic(x, n_sub, h, throttle, fn1, fn2, slot1, slot2, mode,
                       ep, mthr, mspd, mtq,
                       dp, springs, st_a, st_k, inertia, sign, gt, fd,
                       vp, minv, kk, cc, e_crank, e_cyl, arm, out):
    """Integrate the coupled model ``n_sub`` RK4 steps of ``h`` [s] with inputs held.

    On return ``out`` (10,) holds, at the end state: a_v, t_hs, m_h, t_c1, t_c2, t_e, f_shake,
    alpha_hub, jerk, dT_hs/dt. Returns False if the state went non-finite.
    """
    mt, inv_i, tau = _driveline_setup(gt, fd, slot1, slot2, inertia)
    hc, kmax = _engine_setup(ep)
    mm = _mount_setup(minv, kk, cc, e_crank, e_cyl, arm)
    k = np.empty(N_STAGES * NX)  # stage derivatives, stage s at [s NX, (s + 1) NX)
    return _advance_monolithic(x, n_sub, h, throttle, fn1, fn2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                               inertia, sign, vp, kk, cc, e_crank, out, mt, inv_i, tau, hc, kmax, mm, k,
                               np.empty(NX), np.empty(15))


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_monolithic(x, n_sub, h, throttle, fn1, fn2, mode, ep, mthr, mspd, mtq, dp, springs, st_a, st_k,
                        inertia, sign, vp, kk, cc, e_crank, out, mt, inv_i, tau, hc, kmax, mm, k, xt, tq):
    """:func:`advance_monolithic` after the setup (no allocation, no reference counting)."""
    n_stages = k.shape[0] // NX  # 4, from a shape so that LLVM cannot unroll the stage loop
    thr_i, thr_a = _bracket(mthr, throttle)
    for _ in range(n_sub):
        tc1 = 0.0
        tc2 = 0.0
        for st in range(n_stages):
            _rk4_stage_state(x, k, st, NX, h, xt)
            r = _coupled_rhs(xt, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k,
                             inertia, inv_i, sign, mt, tq, vp, e_crank, mm, k, st * NX)
            tc1 = r[3]
            tc2 = r[4]
        _rk4_update(x, k, NX, h)
        if _mode_change_possible(x, fn1, fn2, mode, tc1, tc2, dp):
            t_e = _engine_torque_nc(x[0], x[15], thr_i, thr_a, ep, hc, kmax, mspd, mtq)
            th_w, om_w = _wheel_rel_housing(x, vp, e_crank)
            _update_modes(x, t_e, th_w, om_w, fn1, fn2, mode, dp, springs, st_a, st_k, inertia, mt, tau, h)
        else:
            _track_slip(x, mode, dp)
    # outputs at the end state
    r = _coupled_rhs_nc(x, thr_i, thr_a, fn1, fn2, mode, ep, hc, kmax, mspd, mtq, dp, springs, st_a, st_k, inertia,
                        inv_i, sign, mt, tq, vp, e_crank, mm, k, np.int64(0))
    _store8(r, out)
    out[8], out[9] = _jerk(x, k, 30, out[0], x[15 + 14], out[7], dp[D_K10], dp[D_C10], vp, kk, cc, e_crank)
    for i in range(NX):
        if not np.isfinite(x[i]):
            return False
    return True


# --- co-simulation: driveline --------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def driveline_rhs(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, slot1, slot2, mode,
                  dp, springs, st_a, st_k, inertia, sign, gt, fd, rw, tau, dx, out):
    """Driveline-alone derivative (30,) with the engine torque from its waveform ``torque_wave``
    (:func:`torque_wave_len` values: torque, its speed and angle derivatives, the crank
    prediction's reference) and the wheel from its extrapolation ``wheel`` (:data:`WHEEL_LEN`:
    t_offset, angle, speed, accel relative to the powertrain housing, then the housing
    acceleration terms); the same as one stage
    of :func:`advance_driveline`. ``out`` gets (t_hs, m_h, t_c1, t_c2, t_e, alpha_hub, om_w, a_w,
    alpha_crank); ``tau`` (15,) is not used (kept for the signature). Returns the wheel angle."""
    mt, inv_i, tq = _driveline_setup(gt, fd, slot1, slot2, inertia)
    r = _driveline_stage_nc(xd, t_rel, torque_wave, n_w, h_comm, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                            inertia, inv_i, sign, mt, tq, dx, np.int64(0))
    _store9(r, out)
    return r[9]


@njit(cache=True, error_model="numpy")
def advance_driveline(xd, n_sub, h, h_comm, torque_wave, n_w, wheel, fn1, fn2, slot1, slot2, mode,
                      dp, springs, st_a, st_k, inertia, sign, gt, fd, rw, reaction_wave, out):
    """Integrate the driveline over one window of ``n_sub`` RK4 steps.

    ``torque_wave`` (:func:`torque_wave_len` values): the engine torque of the window, corrected
    to the driveline's own crank motion (:func:`_engine_torque_at`). ``reaction_wave`` (4 n_w,)
    receives the hub angle, speed, acceleration and the housing moment at the ``n_w`` equally
    spaced instants of the window (first = window start). ``out`` (9,) ends with the end-state
    values (t_hs, m_h, t_c1, t_c2, t_e, alpha_hub, om_w, a_w, alpha_crank).
    Returns False if the state went non-finite.
    """
    mt, inv_i, tau = _driveline_setup(gt, fd, slot1, slot2, inertia)
    k = np.empty(N_STAGES * N_DL)
    return _advance_driveline(xd, n_sub, h, h_comm, torque_wave, n_w, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                              inertia, sign, reaction_wave, out, mt, inv_i, tau, k, np.empty(N_DL), np.empty(15))


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_driveline(xd, n_sub, h, h_comm, torque_wave, n_w, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                       inertia, sign, reaction_wave, out, mt, inv_i, tau, k, xt, tq):
    """:func:`advance_driveline` after the setup (no allocation, no reference counting)."""
    n = N_DL
    n_stages = k.shape[0] // n  # 4 (see _advance_monolithic)
    every = n_sub // (n_w - 1)
    t = 0.0
    for s in range(n_sub + 1):
        r = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for st in range(n_stages):
            tt = t + _rk4_stage_state(xd, k, st, n, h, xt)
            r = _driveline_stage(xt, tt, torque_wave, n_w, h_comm, wheel, fn1, fn2, mode, dp, springs, st_a, st_k,
                                 inertia, inv_i, sign, mt, tq, k, st * n)
            if st == 0:
                # the derivative at a step start also gives the reaction samples
                if s % every == 0:
                    j = s // every
                    reaction_wave[j] = xd[14]
                    reaction_wave[n_w + j] = xd[15 + 14]
                    reaction_wave[2 * n_w + j] = r[5]
                    reaction_wave[3 * n_w + j] = r[1]
                if s == n_sub:
                    break
        if s == n_sub:
            _store9(r, out)
            break
        _rk4_update(xd, k, n, h)
        # r: the last stage, at the step end (t_e from the waveform, the wheel extrapolated)
        if _mode_change_possible(xd, fn1, fn2, mode, r[2], r[3], dp):
            _update_modes(xd, r[4], r[9], r[6], fn1, fn2, mode, dp, springs, st_a, st_k, inertia, mt, tau, h)
        else:
            _track_slip(xd, mode, dp)
        t += h
    for i in range(n):
        if not np.isfinite(xd[i]):
            return False
    return True


# --- co-simulation: powertrain on mounts and body ------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _half_shaft_from_hub(xm, t, reaction_wave, n_w, h_comm, k10, c10, vp, e_crank):
    """Half-shaft torque [N m] from the hub waveform and the body/housing state.

    The cut at the half shaft is a compliant joint: the mount unit evaluates the spring with
    the hub motion it receives (interpolated) and its own wheel and housing rotation."""
    th_h = _wave(reaction_wave, 0, n_w, t, h_comm)
    om_h = _wave(reaction_wave, n_w, n_w, t, h_comm)
    psi, psi_d = _housing_rotation(xm, 0, e_crank)
    if vp[V_SLIP] > 0.5:
        return k10 * (th_h - xm[14] + psi) + c10 * (om_h - xm[15] + psi_d)
    rw = vp[V_RW]
    return k10 * (th_h - xm[12] / rw + psi) + c10 * (om_h - xm[13] / rw + psi_d)


@njit(cache=True, error_model="numpy")
def advance_mount(xm, n_sub, h, h_comm, reaction_wave, shake_wave, n_w, k10, c10,
                  vp, minv, kk, cc, e_crank, e_cyl, arm, out):
    """Integrate the powertrain-on-mounts and body over one window with interpolated inputs.

    ``reaction_wave`` (4 n_w,): hub angle [rad], speed [rad/s], acceleration [rad/s^2] and the
    housing moment [N m] at ``n_w`` instants of the window. ``out`` (4,) receives at the window
    end: a_v, jerk, t_hs, m_h. Returns False if non-finite.
    """
    mm = _mount_setup(minv, kk, cc, e_crank, e_cyl, arm)
    return _advance_mount(xm, n_sub, h, h_comm, reaction_wave, shake_wave, n_w, k10, c10, vp, kk, cc, e_crank, out,
                          mm, np.empty(N_STAGES * N_MV), np.empty(N_MV))


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_mount(xm, n_sub, h, h_comm, reaction_wave, shake_wave, n_w, k10, c10, vp, kk, cc, e_crank, out, mm, k,
                   xt):
    """:func:`advance_mount` after the setup (no allocation, no reference counting)."""
    n = N_MV
    n_stages = k.shape[0] // n  # 4 (see _advance_monolithic)
    t = 0.0
    for _ in range(n_sub):
        for st in range(n_stages):
            tt = t + _rk4_stage_state(xm, k, st, n, h, xt)
            t_hs = _half_shaft_from_hub(xt, tt, reaction_wave, n_w, h_comm, k10, c10, vp, e_crank)
            mount_vehicle_fast(xt, 0, t_hs, _wave(reaction_wave, 3 * n_w, n_w, tt, h_comm),
                               _wave(shake_wave, 0, n_w, tt, h_comm), vp, mm, k, st * n)
        _rk4_update(xm, k, n, h)
        t += h
    t_hs = _half_shaft_from_hub(xm, h_comm, reaction_wave, n_w, h_comm, k10, c10, vp, e_crank)
    m_h = reaction_wave[4 * n_w - 1]
    a_v = mount_vehicle_fast(xm, 0, t_hs, m_h, shake_wave[n_w - 1], vp, mm, k, 0)
    out[0] = a_v
    out[1], _ = _jerk(xm, k, 0, a_v, reaction_wave[2 * n_w - 1], reaction_wave[3 * n_w - 1], k10, c10, vp, kk, cc,
                      e_crank)
    out[2] = t_hs
    out[3] = m_h
    for i in range(n):
        if not np.isfinite(xm[i]):
            return False
    return True


ENGINE_D_SPEED = 1e-3  # rad/s: central-difference step of the torque's speed derivative
ENGINE_D_ANGLE = 1e-5  # rad: of its angle derivative


@njit(cache=True, error_model="numpy")
def engine_torque_wave(t_rel0, n_w, h_comm, crank, throttle, ep, mthr, mspd, mtq, wave_out):
    """The driveline's ``torque_wave`` (:func:`torque_wave_len` values) into ``wave_out``: the engine
    torque at ``n_w`` instants ``t_rel0 + k h_comm / (n_w - 1)`` after the crank sample
    ``crank = (angle, speed)`` on its linear prediction, its partial derivatives by the crank
    speed and angle there (central differences of :data:`ENGINE_D_SPEED`, :data:`ENGINE_D_ANGLE`),
    and the reference ``(t_rel0, angle, speed)`` the driveline measures its departure from."""
    hc, kmax = _engine_setup(ep)
    thr_i, thr_a = _bracket(mthr, throttle)
    dw = ENGINE_D_SPEED
    da = ENGINE_D_ANGLE
    for k in range(n_w):
        tau = t_rel0 + k * h_comm / (n_w - 1)
        th = crank[0] + crank[1] * tau
        om = crank[1]
        wave_out[k], _ = engine_torque_and_shake(th, om, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
        tp, _ = engine_torque_and_shake(th, om + dw, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
        tm, _ = engine_torque_and_shake(th, om - dw, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
        wave_out[n_w + k] = (tp - tm) / (2.0 * dw)
        tp, _ = engine_torque_and_shake(th + da, om, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
        tm, _ = engine_torque_and_shake(th - da, om, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
        wave_out[2 * n_w + k] = (tp - tm) / (2.0 * da)
    wave_out[3 * n_w] = t_rel0
    wave_out[3 * n_w + 1] = crank[0]
    wave_out[3 * n_w + 2] = crank[1]


@njit(cache=True, error_model="numpy")
def engine_waveform(t_rel0, n_w, h_comm, crank, throttle, ep, mthr, mspd, mtq, torque_out, shake_out):
    """Engine torque and shaking force at ``n_w`` instants ``t_rel0 + k h_comm / (n_w - 1)``
    after the crank sample ``crank = (angle, speed, accel)``, from its quadratic prediction."""
    hc, kmax = _engine_setup(ep)
    thr_i, thr_a = _bracket(mthr, throttle)
    for k in range(n_w):
        tau = t_rel0 + k * h_comm / (n_w - 1)
        th = crank[0] + crank[1] * tau + 0.5 * crank[2] * tau * tau
        om = crank[1] + crank[2] * tau
        torque_out[k], shake_out[k] = engine_torque_and_shake(th, om, thr_i, thr_a, ep, hc, kmax, mspd, mtq)
