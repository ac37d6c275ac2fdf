"""Powertrain mounting system: mass, stiffness and damping matrices, modal analysis.

Coordinates ``q = (X, Y, Z, theta_x, theta_y, theta_z)`` of the powertrain centre of mass
relative to its static equilibrium on the body, vehicle frame X forward, Y left, Z up
(paper Fig. 3). A point ``p`` of the powertrain moves by ``u = x + theta x p = T(p) q`` with
``T(p) = [I, -skew(p)]``. Mount ``i`` with local axes ``R_i`` (columns u, v, w in the vehicle
frame) and local stiffnesses ``k_u, k_v, k_w`` contributes ``T_i^T R_i diag(k) R_i^T T_i`` to
``K`` (eq. (13): ``E_V = 1/2 q^T K q``) and likewise to ``C`` (eq. (14)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Config
from ..params.schema import MOUNT_NAMES

DOF_NAMES = ("X", "Y", "Z", "theta_x", "theta_y", "theta_z")


def skew(p):
    """Cross-product matrix: ``skew(p) @ v == cross(p, v)``."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def rotation_matrix(roll, pitch, yaw):
    """Local-to-vehicle rotation from roll-pitch-yaw angles [rad] (Z-Y-X convention)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def point_transform(p):
    """``T(p)`` (3, 6): small displacement of material point ``p`` [m] for ``q``."""
    t = np.zeros((3, 6))
    t[:, :3] = np.eye(3)
    t[:, 3:] = -skew(np.asarray(p, float))
    return t


@dataclass(frozen=True)
class MountMatrices:
    """Assembled matrices of the mounting system.

    Attributes
    ----------
    mass : (6, 6) kg, kg m^2
    stiffness : (6, 6) N/m, N m/rad ...
    damping : (6, 6) N s/m ...
    point_stiffness : (3, 3, 6) ``K_i T_i`` per mount: force on the body [N] per unit q
    point_damping : (3, 3, 6) ``C_i T_i`` per mount
    positions : (3, 3) mount positions [m]
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    point_stiffness: np.ndarray
    point_damping: np.ndarray
    positions: np.ndarray


def mass_matrix(cfg: Config) -> np.ndarray:
    """Eq. (12): mass and full inertia tensor (products of inertia enter with minus sign)."""
    m = cfg.mount
    mm = np.zeros((6, 6))
    mm[:3, :3] = np.eye(3) * m.mass_kg
    mm[3:, 3:] = np.array([
        [m.inertia_xx_kg_m2, -m.inertia_xy_kg_m2, -m.inertia_zx_kg_m2],
        [-m.inertia_xy_kg_m2, m.inertia_yy_kg_m2, -m.inertia_yz_kg_m2],
        [-m.inertia_zx_kg_m2, -m.inertia_yz_kg_m2, m.inertia_zz_kg_m2],
    ])
    return mm


def assemble(cfg: Config) -> MountMatrices:
    """Assemble M, K, C from the three mounts (with ``stiffness_scale``, ``damping_scale``)."""
    m = cfg.mount
    kk = np.zeros((6, 6))
    cc = np.zeros((6, 6))
    pk = np.zeros((3, 3, 6))
    pc = np.zeros((3, 3, 6))
    pos = np.zeros((3, 3))
    for i, name in enumerate(MOUNT_NAMES):
        mp = getattr(m, name)
        r = rotation_matrix(*mp.orientation_rad)
        t = point_transform(mp.position_m)
        kl = r @ np.diag(np.asarray(mp.stiffness_n_per_m) * m.stiffness_scale) @ r.T
        cl = r @ np.diag(np.asarray(mp.damping_n_s_per_m) * m.damping_scale) @ r.T
        kk += t.T @ kl @ t
        cc += t.T @ cl @ t
        pk[i] = kl @ t
        pc[i] = cl @ t
        pos[i] = mp.position_m
    return MountMatrices(mass_matrix(cfg), kk, cc, pk, pc, pos)


def crank_axis_vector(cfg: Config) -> np.ndarray:
    """Unit vector of the crank (and wheel) axis in the vehicle frame."""
    return {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0])}[cfg.mount.crank_axis]


@dataclass(frozen=True)
class ModalResult:
    """Undamped rigid-body modes of the powertrain on its mounts.

    Attributes
    ----------
    frequencies_hz : (6,) ascending
    shapes : (6, 6) mass-normalised mode shapes, one per column
    energy_fraction : (6, 6) kinetic-energy share of DOF k (row) in mode r (column), sums to 1
    dominant_dof : tuple of str, the DOF with the largest energy share per mode
    torque_roll_axis : (3,) unit direction of the rotation a pure crank-axis torque produces
    """

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    energy_fraction: np.ndarray
    dominant_dof: tuple
    torque_roll_axis: np.ndarray


def modal_analysis(cfg: Config) -> ModalResult:
    """Six natural frequencies and the kinetic-energy distribution (decoupling) matrix."""
    from scipy.linalg import eigh

    mats = assemble(cfg)
    w2, phi = eigh(mats.stiffness, mats.mass)
    w2 = np.clip(w2, 0.0, None)
    freqs = np.sqrt(w2) / (2.0 * np.pi)
    energy = np.zeros((6, 6))
    for r in range(6):
        v = phi[:, r]
        e = v * (mats.mass @ v)
        energy[:, r] = e / e.sum()
    dominant = tuple(DOF_NAMES[int(np.argmax(energy[:, r]))] for r in range(6))
    jrot = mats.mass[3:, 3:]
    tra = np.linalg.solve(jrot, crank_axis_vector(cfg))
    tra = tra / np.linalg.norm(tra)
    return ModalResult(freqs, phi, energy, dominant, tra)


def static_deflection(cfg: Config, wrench) -> np.ndarray:
    """Static displacement ``q`` (6,) under a constant wrench (6,) on the powertrain: K q = W."""
    return np.linalg.solve(assemble(cfg).stiffness, np.asarray(wrench, float))


# Plausibility limits of a transverse three-point layout (relative to the powertrain centre of
# mass, vehicle axes; docs/model.md, "Powertrain on mounts"): engine-bay envelope, mount axes near
# the vehicle axes, the torque rod's stiff axis near X, rigid-body modes between 5 and 20 Hz
# (isolation from idle firing at 25 Hz needs them below about 25 / sqrt(2) Hz), roll about the
# crank axis decoupled by at least 80 % of its energy.
ENVELOPE_M = {"x": (-0.45, 0.45), "y": (-0.55, 0.55), "z": (-0.25, 0.30)}
AXIS_TOLERANCE_DEG = 30.0
TORQUE_ROD_TOLERANCE_DEG = 20.0
MODE_BAND_HZ = (5.0, 20.0)
ROLL_DECOUPLING_MIN = 0.80


def mount_axes(cfg: Config) -> dict:
    """Per mount: position [m] and its three local stiffness axes in vehicle coordinates
    (unit vectors, the columns of the mount's rotation) with their stiffnesses [N/m]."""
    out = {}
    for name in MOUNT_NAMES:
        mp = getattr(cfg.mount, name)
        r = rotation_matrix(*mp.orientation_rad)
        k = np.asarray(mp.stiffness_n_per_m, float) * cfg.mount.stiffness_scale
        out[name] = {"position_m": [float(v) for v in mp.position_m],
                     "axes": [{"direction": [float(v) for v in r[:, a]], "stiffness_n_per_m": float(k[a])}
                              for a in range(3)]}
    return out


def _angle_to_nearest_axis_deg(d) -> float:
    return float(np.degrees(np.arccos(min(1.0, float(np.max(np.abs(d)))))))


def layout_checks(cfg: Config, modal: ModalResult | None = None) -> list[dict]:
    """The plausibility checks of the mount layout: each a dict with ``name``, ``value``,
    ``limit`` (text) and ``pass``."""
    modal = modal_analysis(cfg) if modal is None else modal
    axes = mount_axes(cfg)
    checks = []
    for name in MOUNT_NAMES:
        p = axes[name]["position_m"]
        for k, ax in enumerate("xyz"):
            lo, hi = ENVELOPE_M[ax]
            checks.append({"name": f"{name} position {ax} [m]", "value": p[k], "limit": f"[{lo}, {hi}]",
                           "pass": bool(lo <= p[k] <= hi)})
        worst = max(_angle_to_nearest_axis_deg(a["direction"]) for a in axes[name]["axes"])
        checks.append({"name": f"{name} axes: largest angle to a vehicle axis [deg]", "value": worst,
                       "limit": f"<= {AXIS_TOLERANCE_DEG}", "pass": bool(worst <= AXIS_TOLERANCE_DEG)})
    stiff = max(axes["rear"]["axes"], key=lambda a: a["stiffness_n_per_m"])["direction"]
    rod = float(np.degrees(np.arccos(min(1.0, abs(stiff[0])))))
    checks.append({"name": "rear (torque rod) stiff axis: angle to X [deg]", "value": rod,
                   "limit": f"<= {TORQUE_ROD_TOLERANCE_DEG}", "pass": bool(rod <= TORQUE_ROD_TOLERANCE_DEG)})
    f = modal.frequencies_hz
    lo, hi = MODE_BAND_HZ
    checks.append({"name": "lowest mode [Hz]", "value": float(f[0]), "limit": f">= {lo}", "pass": bool(f[0] >= lo)})
    checks.append({"name": "highest mode [Hz]", "value": float(f[-1]), "limit": f"<= {hi}", "pass": bool(f[-1] <= hi)})
    share = float(np.max(roll_decoupling(cfg, modal)))
    checks.append({"name": "roll about the torque-roll axis: energy share in its mode", "value": share,
                   "limit": f">= {ROLL_DECOUPLING_MIN}", "pass": bool(share >= ROLL_DECOUPLING_MIN)})
    return checks


def roll_decoupling(cfg: Config, modal: ModalResult | None = None) -> np.ndarray:
    """Per mode, the share of its kinetic energy that is rotation about the torque-roll axis:
    the mass-weighted squared cosine ``(u^T M v)^2 / ((u^T M u)(v^T M v))`` between the mode
    shape ``v`` and the pure rotation ``u`` about that axis (1 = the mode is that roll alone)."""
    modal = modal_analysis(cfg) if modal is None else modal
    mass = mass_matrix(cfg)
    u = np.concatenate([np.zeros(3), modal.torque_roll_axis])
    mu = mass @ u
    out = np.empty(6)
    for r in range(6):
        v = modal.shapes[:, r]
        out[r] = float(v @ mu) ** 2 / (float(u @ mu) * float(v @ (mass @ v)))
    return out
