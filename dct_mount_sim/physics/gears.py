"""Gear pairs: geometry and time-varying mesh stiffness, eqs. (7)-(9) and (40)-(43).

Spur form (eq. (9), Fig. 2b). Mesh stiffness alternates between single-tooth (``k_s``) and
double-tooth (``2 k_s``) contact; within one mesh period the double-contact share is
``eps_a - 1`` (transverse contact ratio ``1 < eps_a < 2``). Its Fourier series is

``k(theta_1) = k_s eps_a + sum_l a_l cos(l (Z_1 theta_1 + gamma))``,
``a_l = 2 k_s sin(l pi (eps_a - 1)) / (l pi)``, ``gamma = -pi (eps_a - 1)``,

so the mean is ``k_s eps_a`` and the period in the driving-gear angle is ``2 pi / Z_1``.

Helical form. Along the face width the contact lines of a helical pair are shifted by
``eps_b`` base pitches in all (overlap ratio); slicing the face into thin spur gears and summing
their stiffness (the total contact-line length) averages the spur waveform over ``eps_b`` mesh
periods, which multiplies harmonic ``l`` by ``sinc(l eps_b) = sin(pi l eps_b) / (pi l eps_b)``
and leaves the mean unchanged. ``eps_b = 0`` (helix angle 0) is the spur form.

Both contact ratios come from each pair's geometry (:func:`contact_ratios`): pitch radii from
the centre distance and the ratio, transverse module from the pinion's tooth count, standard
addendum (one normal module, no profile shift) and the transverse pressure angle
``gears.pressure_angle_rad``:

``eps_a = (sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(alpha_t)) / (pi m_t cos(alpha_t))``,
``eps_b = b sin(beta) / (pi m_n)``, ``m_n = m_t cos(beta)`` (ISO 21771 / ISO 6336-1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..params.schema import EVEN_GEARS, ODD_GEARS

# gear-table columns (per path, per slot)
G_R1, G_R2, G_Z, G_KMEAN, G_C, G_ENGAGED, G_GAMMA, G_A0 = 0, 1, 2, 3, 4, 5, 6, 7


def contact_ratios(r1: float, r2: float, z1: float, alpha_t: float, helix_angle: float, face_width: float):
    """Transverse contact ratio ``eps_a`` and overlap ratio ``eps_b`` of a pair with pitch radii
    ``r1``, ``r2`` [m] (pinion ``z1`` teeth), transverse pressure angle ``alpha_t`` and helix
    angle [rad], face width [m]; standard addendum of one normal module, no profile shift."""
    m_t = 2.0 * r1 / z1
    m_n = m_t * math.cos(helix_angle)
    rb1, rb2 = r1 * math.cos(alpha_t), r2 * math.cos(alpha_t)
    ra1, ra2 = r1 + m_n, r2 + m_n
    path = math.sqrt(ra1 * ra1 - rb1 * rb1) + math.sqrt(ra2 * ra2 - rb2 * rb2) - (r1 + r2) * math.sin(alpha_t)
    eps_a = path / (math.pi * m_t * math.cos(alpha_t))
    eps_b = face_width * math.sin(helix_angle) / (math.pi * m_n)
    return eps_a, eps_b


def mesh_fourier(single_tooth_stiffness: float, contact_ratio: float, n_harmonics: int,
                 overlap_ratio: float = 0.0):
    """Mean, Fourier coefficients (n,) and phase of the mesh stiffness [N/m].

    ``contact_ratio`` is the transverse contact ratio ``eps_a``; ``overlap_ratio`` (helical
    overlap ratio ``eps_b``) multiplies harmonic ``l`` by ``sinc(l eps_b)``; 0 gives the
    spur-gear waveform of eq. (9).
    """
    d = contact_ratio - 1.0
    ks = single_tooth_stiffness

    def smooth(l):
        x = l * math.pi * overlap_ratio
        return 1.0 if x == 0 else math.sin(x) / x

    a = np.array([2.0 * ks * math.sin(l * math.pi * d) / (l * math.pi) * smooth(l)
                  for l in range(1, n_harmonics + 1)])
    return ks * contact_ratio, a, -math.pi * d


@njit(cache=True, inline="always", error_model="numpy")
def mesh_stiffness(theta1, z1, kmean, gamma, coeffs):
    """Mesh stiffness [N/m] at driving-gear angle theta1 [rad] (eq. (9))."""
    c1 = np.cos(z1 * theta1 + gamma)
    k = kmean
    c_prev = 1.0
    c_cur = c1
    for l in range(coeffs.shape[0]):
        k += coeffs[l] * c_cur  # cos((l + 1) phase) by the Chebyshev recurrence
        c_prev, c_cur = c_cur, 2.0 * c1 * c_cur - c_prev
    return k


@njit(cache=True, inline="always", error_model="numpy")
def mesh_force(rows, m, th1, th2, om1, om2):
    """Mesh force [N] of row ``m`` of ``rows`` between driving gear (angle th1, speed om1) and
    driven gear (th2, om2): ``k(th1) (r1 th1 - r2 th2) + c (r1 om1 - r2 om2)`` with ``k`` of
    eq. (9) (:func:`mesh_stiffness`); 0 when not engaged."""
    if rows[m, G_ENGAGED] == 0.0:
        return 0.0
    r1 = rows[m, G_R1]
    r2 = rows[m, G_R2]
    c1 = np.cos(rows[m, G_Z] * th1 + rows[m, G_GAMMA])
    k = rows[m, G_KMEAN]
    c_prev = 1.0
    c_cur = c1
    for l in range(rows.shape[1] - G_A0):
        k += rows[m, G_A0 + l] * c_cur
        c_prev, c_cur = c_cur, 2.0 * c1 * c_cur - c_prev
    return k * (r1 * th1 - r2 * th2) + rows[m, G_C] * (r1 * om1 - r2 * om2)


def gear_slot(path: int, gear: int) -> int:
    """Table slot of ``gear`` on ``path`` (0 odd, 1 even); ValueError if not on that shaft."""
    table = ODD_GEARS if path == 0 else EVEN_GEARS
    if gear not in table:
        raise ValueError(f"gear {gear} is not on the {'odd' if path == 0 else 'even'} shaft (allowed {table})")
    return table.index(gear)


@dataclass(frozen=True)
class PairGeometry:
    """One gear pair: name, table location (``path``, ``slot``; slot -1 for a final drive),
    base radii [m] (``r2`` negative for reverse), pinion teeth, contact and overlap ratio."""

    name: str
    path: int
    slot: int
    r1: float
    r2: float
    z1: float
    eps_alpha: float
    eps_beta: float


def pair_geometries(cfg) -> list[PairGeometry]:
    """Every gear pair of ``cfg.gears``: the shifting gears (1-7, reverse) and both final drives."""
    g = cfg.gears
    alpha = g.pressure_angle_rad
    cosa = math.cos(alpha)
    out = []
    for path, gears in ((0, ODD_GEARS), (1, EVEN_GEARS)):
        for slot, gear in enumerate(gears):
            if gear == 0:
                continue
            if gear == -1:
                ratio, z, sign, name = g.reverse_ratio, g.reverse_pinion_teeth, -1.0, "reverse"
            else:
                ratio, z, sign, name = g.ratios[gear - 1], g.pinion_teeth[gear - 1], 1.0, f"gear {gear}"
            a = g.center_distance_m
            rp1, rp2 = a / (1.0 + ratio), a * ratio / (1.0 + ratio)
            ea, eb = contact_ratios(rp1, rp2, z, alpha, g.helix_angle_rad, g.face_width_m)
            out.append(PairGeometry(name, path, slot, rp1 * cosa, sign * rp2 * cosa, z, ea, eb))
    ring_p = g.ring_gear_base_radius_m / cosa
    for path, ratio in enumerate((g.final_drive1_ratio, g.final_drive2_ratio)):
        z = g.final_drive_pinion_teeth[path]
        ea, eb = contact_ratios(ring_p / ratio, ring_p, z, alpha, g.helix_angle_rad, g.final_drive_face_width_m)
        out.append(PairGeometry(f"final drive {path + 1}", path, -1, g.ring_gear_base_radius_m / ratio,
                                g.ring_gear_base_radius_m, z, ea, eb))
    return out


def build_gear_table(cfg):
    """Per-path, per-slot mesh data of the shifting gears and of the two final drives, without
    the mesh damping (column ``G_C`` is 0; :func:`dct_mount_sim.physics.driveline.mesh_mode_damping`
    sets it from the assembled chain).

    Returns
    -------
    gear_table : ndarray (2, 5, 7 + L)
        Columns r1 [m], r2 [m] (negative for reverse), Z1, mean stiffness [N/m],
        damping [N s/m], engaged flag, gamma [rad], Fourier coefficients [N/m].
    fd_table : ndarray (2, 7 + L)
        The same for final drive 1 (pinion 1 -> ring) and 2 (pinion 2 -> ring).
    """
    g = cfg.gears
    L = g.mesh_harmonics
    table = np.zeros((2, 5, G_A0 + L))
    fd = np.zeros((2, G_A0 + L))
    for p in pair_geometries(cfg):
        kmean, coeffs, gamma = mesh_fourier(g.single_tooth_stiffness_n_per_m, p.eps_alpha, L, p.eps_beta)
        row = table[p.path, p.slot] if p.slot >= 0 else fd[p.path]
        row[G_R1], row[G_R2], row[G_Z], row[G_KMEAN], row[G_ENGAGED] = p.r1, p.r2, p.z1, kmean, 1.0
        row[G_GAMMA] = gamma
        row[G_A0:] = coeffs
    return table, fd


def stiffness_ripple(row, n: int = 2000) -> float:
    """Peak-to-peak over mean of the mesh stiffness of a gear-table row over one mesh period."""
    z = row[G_Z]
    th = np.linspace(0.0, 2.0 * math.pi / z, n, endpoint=False)
    k = np.array([mesh_stiffness(t, z, row[G_KMEAN], row[G_GAMMA], row[G_A0:]) for t in th])
    return float((k.max() - k.min()) / row[G_KMEAN])
