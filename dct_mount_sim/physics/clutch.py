"""Dry clutch: friction radius eq. (5), linearised Stribeck friction, eqs. (4) and (6).

The clutch is *open* when its normal force is zero (capacity zero), *slipping* while the
drum and disc speeds differ, and *locked* from a zero crossing of the slip with the torque
needed to keep both sides together within the kinetic capacity until that torque has
exceeded the static capacity through the pre-sliding displacement (the rules:
:func:`dct_mount_sim.physics.driveline.update_clutch_modes_mt`). The lock torque itself is
computed in :mod:`dct_mount_sim.physics.driveline` from the torque balance (eq. (6)).
"""

from __future__ import annotations

from numba import njit


def friction_radius(inner_radius_m: float, outer_radius_m: float) -> float:
    """Equivalent friction radius, eq. (5): 2 (R2^3 - R1^3) / (3 (R2^2 - R1^2)) [m]."""
    r1, r2 = inner_radius_m, outer_radius_m
    return 2.0 * (r2**3 - r1**3) / (3.0 * (r2**2 - r1**2))


@njit(cache=True, inline="always", error_model="numpy")
def friction_coefficient(slip_abs, mu_static, mu_kinetic, stribeck_speed):
    """Linearised Stribeck curve: mu_static at zero slip falling linearly to mu_kinetic."""
    if slip_abs >= stribeck_speed:
        return mu_kinetic
    return mu_static - (mu_static - mu_kinetic) * slip_abs / stribeck_speed


@njit(cache=True, inline="always", error_model="numpy")
def slip_torque(slip, direction, normal_force, surfaces, radius, mu_static, mu_kinetic, stribeck_speed, tol):
    """Torque [N m] transmitted from drum to disc while slipping (eq. (4), N mu F_n R).

    ``direction`` (+1/-1) is used when |slip| < tol so the torque sign is defined at zero slip.
    """
    a = abs(slip)
    mu = friction_coefficient(a, mu_static, mu_kinetic, stribeck_speed)
    cap = surfaces * mu * normal_force * radius
    if a > tol:
        return cap if slip > 0 else -cap
    return cap * direction


@njit(cache=True, inline="always", error_model="numpy")
def static_capacity(normal_force, surfaces, radius, mu_static):
    """Largest torque [N m] a locked clutch holds."""
    return surfaces * mu_static * normal_force * radius
