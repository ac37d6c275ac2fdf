"""The driveline unit's view of the wheel: its motion relative to the housing at the window start.

Compiled (numba, ``cache=True``) because it runs once per tick on a handful of scalars and a
short waveform, where numpy's per-call overhead costs more than the arithmetic. The arithmetic
is that of the formulas in :meth:`.units.DrivelineUnit._wheel_relative`'s docstring, in the same
order of operations (the waveform sum is numpy's pairwise summation, :func:`_pairwise_sum`), so
the results are the bits the numpy version gave (``test/physics/test_frame.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def _pairwise_sum(a, n):
    """``np.sum(a[:n])`` for ``n <= 128`` with numpy's summation order (eight partial sums)."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = a[j]
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += a[i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[i]
        i += 1
    return res


@njit(cache=True, error_model="numpy")
def wheel_relative(wi, t_n, h_comm, last_wave, use_last, moment_off, n_w, g, hist, out):
    """Wheel motion relative to the housing at ``t_n`` and the frame term, into ``out`` (9,).

    Parameters
    ----------
    wi : (7,) the mount unit's ``wheel_state``: t, wheel angle, speed, acceleration, housing
        angle, rate and acceleration about the crank axis.
    t_n, h_comm : window start and length [s].
    last_wave : the last window's ``reaction_waveform`` (any array when ``use_last`` is False).
    use_last : the frame term from the last window's housing moment (its waveform exists and
        ``wi`` is one window old).
    moment_off, n_w : offset and length of the housing moment in ``last_wave``.
    g : housing compliance ``e^T J^-1 e`` [1/(kg m^2)].
    hist : (3,) the frame rest's history: count (0, 1, 2), then r at t_(n-3), t_(n-2);
        updated in place when ``use_last``.

    The frame term over the window is ``psi_dd(t) = r(t) + g M_h(t)``: the housing's response
    ``g M_h`` to the moment the driveline computes, plus the rest ``r`` (mount and shaking
    forces), extrapolated by the Newton backward parabola through its values at ``t_(n-3)``,
    ``t_(n-2)``, ``t_(n-1)``: ``r1 + (a + 1) d1 + (a + 1)(a + 2) d2 / 2`` in ``a = (t - t_n) / h``,
    with the backward differences ``d1``, ``d2`` of ``r``.
    """
    t_w, ang, spd, w_acc = wi[0], wi[1], wi[2], wi[3]
    h_ang, h_rate, h_acc = wi[4], wi[5], wi[6]
    tau = t_n - t_w
    th = ang + spd * tau + 0.5 * w_acc * tau * tau
    om = spd + w_acc * tau
    psi = h_ang + h_rate * tau + 0.5 * h_acc * tau * tau
    psi_d = h_rate + h_acc * tau
    psi_dd = h_acc
    f0, f1, f2, f3, f4 = h_acc, 0.0, 0.0, 0.0, 0.0
    if use_last and abs(tau - h_comm) < 1e-12:
        dt = h_comm / (n_w - 1)
        m0 = last_wave[moment_off]
        acc = np.empty(n_w)
        for i in range(n_w):
            acc[i] = g * (last_wave[moment_off + i] - m0)
        vel = np.empty(n_w)
        vel[0] = 0.0
        run = 0.5 * (acc[1] + acc[0]) * dt
        vel[1] = run
        for i in range(1, n_w - 1):  # np.cumsum: a running sum from the first term
            run += 0.5 * (acc[i + 1] + acc[i]) * dt
            vel[i + 1] = run
        seg = np.empty(n_w - 1)
        for i in range(n_w - 1):
            seg[i] = 0.5 * (vel[i + 1] + vel[i]) * dt
        psi += _pairwise_sum(seg, n_w - 1)
        psi_d += vel[n_w - 1]
        psi_dd += acc[n_w - 1]
        m_ref = last_wave[3 * n_w]
        r1 = h_acc - g * m_ref
        count = int(hist[0])
        d1 = 0.0
        d2 = 0.0
        if count >= 1:
            d1 = r1 - hist[2]
        if count >= 2:
            d2 = r1 - 2.0 * hist[2] + hist[1]
        hist[1] = hist[2]
        hist[2] = r1
        hist[0] = min(count + 1, 2)
        f0 = g * m_ref + r1 + d1 + d2
        f1 = m_ref
        f2 = g
        f3 = (d1 + 1.5 * d2) / h_comm
        f4 = 0.5 * d2 / (h_comm * h_comm)
    out[0] = 0.0
    out[1] = th - psi
    out[2] = om - psi_d
    out[3] = w_acc - psi_dd
    out[4] = f0
    out[5] = f1
    out[6] = f2
    out[7] = f3
    out[8] = f4
