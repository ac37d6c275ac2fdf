"""Engine dynamic torque, paper eq. (1), and the engine's free shaking force, eq. (15).

``T_e = T_em (1 + sum_n A_n sin(n theta + phi_n)) + T_reci``

* ``T_em`` mean torque from a throttle / speed map (bilinear interpolation).
* gas-torque harmonics of orders 2, 4, 6 (amplitude relative to ``T_em``, phase).
* ``T_reci`` reciprocating-inertia torque of a four-cylinder (cylinders 1, 4 at crank angle
  theta, 2, 3 at theta + pi), from exact slider-crank kinematics at the current crank speed.

The shaking force is the sum of the pistons' inertia forces along the cylinder axis; for a
four-cylinder the first order cancels and ``F ~ 4 m r lambda omega^2 cos 2 theta`` remains.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import Config

# indices into the packed engine parameter vector
E_MASS, E_RADIUS, E_LAMBDA, E_NHARM = 0, 1, 2, 3
E_HARM0 = 4  # then (order, amplitude, phase) triples


def pack_engine(cfg: Config):
    """Pack engine parameters for the kernels.

    Returns
    -------
    p : ndarray, shape (4 + 3 n_harm,)
        Scalar parameters and harmonic triples.
    map_throttle : ndarray, shape (n_t,)
    map_speed : ndarray, shape (n_s,)  [rad/s]
    map_torque : ndarray, shape (n_t, n_s)  [N m]
    """
    e = cfg.engine
    n = len(e.harmonic_orders)
    p = np.zeros(4 + 3 * n)
    p[E_MASS] = e.reciprocating_mass_kg
    p[E_RADIUS] = e.crank_radius_m
    p[E_LAMBDA] = e.rod_ratio
    p[E_NHARM] = n
    for i in range(n):
        p[E_HARM0 + 3 * i] = e.harmonic_orders[i]
        p[E_HARM0 + 3 * i + 1] = e.harmonic_amplitudes[i]
        p[E_HARM0 + 3 * i + 2] = e.harmonic_phases_rad[i]
    return (p, np.asarray(e.map_throttle, float), np.asarray(e.map_speed_rpm, float) * np.pi / 30.0,
            np.asarray(e.map_torque_n_m, float))


@njit(cache=True, inline="always", error_model="numpy")
def _bracket(xs, x):
    n = xs.shape[0]
    if x <= xs[0]:
        return 0, 0.0
    if x >= xs[n - 1]:
        return n - 2, 1.0
    i = 0
    while xs[i + 1] < x:
        i += 1
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


@njit(cache=True, inline="always", error_model="numpy")
def mean_torque(throttle, speed_rad_s, map_throttle, map_speed, map_torque):
    """Mean engine torque [N m] from the throttle (0..1) / speed [rad/s] map (clamped)."""
    i, a = _bracket(map_throttle, throttle)
    j, b = _bracket(map_speed, speed_rad_s)
    t00 = map_torque[i, j]
    t01 = map_torque[i, j + 1]
    t10 = map_torque[i + 1, j]
    t11 = map_torque[i + 1, j + 1]
    return (1 - a) * ((1 - b) * t00 + b * t01) + a * ((1 - b) * t10 + b * t11)


@njit(cache=True, inline="always", error_model="numpy")
def _slider(s, c, r, lam):
    """Piston displacement derivatives at crank angle phi given s = sin(phi), c = cos(phi):
    (dx/dphi, d2x/dphi2) [m/rad, m/rad^2]."""
    d = np.sqrt(1.0 - lam * lam * s * s)
    dx = -r * s - r * lam * s * c / d
    ddx = -r * c - r * lam * ((c * c - s * s) / d + lam * lam * s * s * c * c / (d * d * d))
    return dx, ddx


@njit(cache=True, inline="always", error_model="numpy")
def reciprocating_torque(theta, omega, p):
    """Reciprocating-inertia torque on the crank [N m] of the four-cylinder at constant speed."""
    m = p[E_MASS]
    r = p[E_RADIUS]
    lam = p[E_LAMBDA]
    s = np.sin(theta)
    c = np.cos(theta)
    dx1, ddx1 = _slider(s, c, r, lam)
    dx2, ddx2 = _slider(-s, -c, r, lam)
    return -2.0 * m * omega * omega * (ddx1 * dx1 + ddx2 * dx2)


@njit(cache=True, inline="always", error_model="numpy")
def shaking_force(theta, omega, p):
    """Free inertia force of the pistons on the block along the cylinder axis [N]."""
    m = p[E_MASS]
    r = p[E_RADIUS]
    lam = p[E_LAMBDA]
    s = np.sin(theta)
    c = np.cos(theta)
    _, ddx1 = _slider(s, c, r, lam)
    _, ddx2 = _slider(-s, -c, r, lam)
    return -2.0 * m * omega * omega * (ddx1 + ddx2)


@njit(cache=True, inline="always", error_model="numpy")
def dynamic_torque(theta, omega, t_mean, p):
    """Engine torque on the crank, eq. (1) [N m] for crank angle theta [rad], speed omega [rad/s]."""
    n = int(p[E_NHARM])
    h = 0.0
    for i in range(n):
        order = p[E_HARM0 + 3 * i]
        amp = p[E_HARM0 + 3 * i + 1]
        ph = p[E_HARM0 + 3 * i + 2]
        h += amp * np.sin(order * theta + ph)
    return t_mean * (1.0 + h) + reciprocating_torque(theta, omega, p)


@njit(cache=True, inline="always", error_model="numpy")
def engine_torque(theta, omega, throttle, p, map_throttle, map_speed, map_torque):
    """Complete engine torque: map mean torque at (throttle, omega) plus dynamics [N m]."""
    tm = mean_torque(throttle, omega, map_throttle, map_speed, map_torque)
    return dynamic_torque(theta, omega, tm, p)
