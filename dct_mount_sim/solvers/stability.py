"""Checks of a configuration that need the assembled model, made where a run is set up.

Parameter validation (:mod:`dct_mount_sim.params.validate`) reads the parameters only. What
depends on the model is checked here, with the same one-line :class:`ConfigError` naming the key:

- the powertrain's inertia tensor and the mounts' stiffness matrix are positive definite (the
  mounts hold the powertrain in all six directions);
- every gear pair's transverse contact ratio lies between 1 and 2 (the single/double contact
  form of eq. (9));
- ``solver.step_s`` and ``cosim.substep_s`` are below the explicit RK4 limit of the linearised
  driveline, its fastest mode and its damped eigenvalues (the mesh damping on the light ring
  gear gives a fast real pole), and divide ``cosim.h_comm_s`` into whole steps;
- ``cosim.waveform_samples - 1`` divides the co-simulation sub-steps of a communication step.

:func:`load_run_config` (``params.load_config`` plus :func:`check_model`) is what the command
line, the studies and the ROS backend load a run with; :func:`~dct_mount_sim.solvers.monolithic.run_monolithic`
and :func:`~dct_mount_sim.cosim.units.build_units` check again, so no path runs an unchecked model.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..params import Config, load_config
from ..physics.driveline import damped_rk4_step_limit
from ..physics.gears import pair_geometries
from ..physics.mounts import assemble, mass_matrix
from ..plant import Plant

RK4_STEP_LIMIT = 2.5
"""Largest ``h * omega_max`` accepted: explicit RK4 is stable on the imaginary axis up to
``2 sqrt(2) = 2.83``; 2.5 leaves a margin for the modes the linearisation leaves out."""


def check_model(cfg: Config) -> None:
    """Raise :class:`ConfigError` if ``cfg`` (accepted by ``params.load_config``) is not a
    runnable model (see the module text). The mount checks come first: a singular stiffness
    matrix has no static deflection, so :class:`~dct_mount_sim.plant.Plant` cannot be built."""
    if np.min(np.linalg.eigvalsh(mass_matrix(cfg)[3:, 3:])) <= 0:
        raise ConfigError("mount.inertia_*: the inertia tensor is not positive definite")
    if np.min(np.linalg.eigvalsh(assemble(cfg).stiffness)) <= 0:
        raise ConfigError("mount.*.position_m: the mounts do not hold the powertrain in all six directions "
                          "(stiffness matrix not positive definite: mounts coincident or in one line)")
    for pair in pair_geometries(cfg):
        if not 1.0 < pair.eps_alpha < 2.0:
            raise ConfigError(f"gears.pinion_teeth: {pair.name} has a transverse contact ratio of {pair.eps_alpha:.3f} "
                              "from its geometry; eq. (9) needs 1 < eps_alpha < 2")
    s, co = cfg.solver, cfg.cosim
    plant = Plant(cfg)
    w_max = plant.highest_frequency_rad_s()
    limit = min(RK4_STEP_LIMIT / w_max, damped_rk4_step_limit(plant.driveline, RK4_STEP_LIMIT / 2.0 ** 1.5)[0])
    for key, step in (("solver.step_s", s.step_s), ("cosim.substep_s", co.substep_s)):
        if step > limit:
            raise ConfigError(f"{key}: {step:g} s is larger than stable for RK4 (limit {limit:.3g} s, "
                              f"fastest driveline mode {w_max / 6.283185307:.0f} Hz)")
        n_sub = co.h_comm_s / step
        if abs(n_sub - round(n_sub)) > 1e-6 or round(n_sub) < 1:
            raise ConfigError(f"{key}: must divide cosim.h_comm_s ({co.h_comm_s}) into whole steps, got {step}")
    n_sub = round(co.h_comm_s / co.substep_s)
    if co.waveform_samples < 2 or n_sub % (co.waveform_samples - 1) != 0:
        raise ConfigError(f"cosim.waveform_samples: waveform_samples - 1 must divide the {n_sub} "
                          f"co-simulation sub-steps per communication step, got {co.waveform_samples}")


def load_run_config(scenario: str, overrides=(), no_mount: bool = False, vehicle_path: str | None = None) -> Config:
    """``params.load_config`` and :func:`check_model`: the configuration of a run.

    Same arguments as :func:`dct_mount_sim.params.load_config`; raises :class:`ConfigError`.
    """
    cfg = load_config(scenario, list(overrides), no_mount=no_mount, vehicle_path=vehicle_path)
    check_model(cfg)
    return cfg
