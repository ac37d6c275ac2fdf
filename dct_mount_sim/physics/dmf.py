"""Dual-mass flywheel spring: multi-stage piecewise-linear, odd-symmetric (paper Fig. 1b)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def dmf_spring_torque(twist_rad, stage_angles, stage_stiffness):
    """Spring torque [N m] for the twist primary - secondary [rad].

    ``stage_angles`` (n,) are increasing breakpoints [rad]; ``stage_stiffness`` (n + 1,)
    the slope of each stage [N m/rad]. Continuous and odd in the twist.
    """
    a = abs(twist_rad)
    torque = 0.0
    prev = 0.0
    n = stage_angles.shape[0]
    for i in range(n):
        if a <= stage_angles[i]:
            torque += stage_stiffness[i] * (a - prev)
            return torque if twist_rad >= 0 else -torque
        torque += stage_stiffness[i] * (stage_angles[i] - prev)
        prev = stage_angles[i]
    torque += stage_stiffness[n] * (a - prev)
    return torque if twist_rad >= 0 else -torque


@njit(cache=True, inline="always", error_model="numpy")
def dmf_spring_energy(twist_rad, stage_angles, stage_stiffness):
    """Potential energy [J] stored at the given twist (for energy-balance checks)."""
    a = abs(twist_rad)
    e = 0.0
    prev = 0.0
    t_prev = 0.0
    n = stage_angles.shape[0]
    for i in range(n + 1):
        hi = stage_angles[i] if i < n else 1e300
        seg_end = a if a < hi else hi
        if seg_end > prev:
            d = seg_end - prev
            e += t_prev * d + 0.5 * stage_stiffness[i] * d * d
            t_prev += stage_stiffness[i] * d
        if a <= hi:
            break
        prev = hi
    return e
