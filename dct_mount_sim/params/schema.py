"""Frozen, unit-bearing parameter dataclasses.

Field names carry their SI unit (``stiffness_n_per_m``); the YAML files in ``config/`` use the
same names. Loading and validation live in :mod:`dct_mount_sim.params.loader`.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec = tuple[float, ...]
Mat = tuple[tuple[float, ...], ...]

ODD_GEARS = (0, 1, 3, 5, 7)
"""Gears of the odd sub-shaft (clutch 1) by slot; 0 = neutral. ``initial.odd_gear`` is one of them."""
EVEN_GEARS = (0, 2, 4, 6, -1)
"""Gears of the even sub-shaft (clutch 2) by slot; 0 = neutral, -1 = reverse."""


@dataclass(frozen=True)
class EngineParams:
    idle_speed_rpm: float
    map_throttle: Vec
    map_speed_rpm: Vec
    map_torque_n_m: Mat
    harmonic_orders: Vec
    harmonic_amplitudes: Vec
    harmonic_phases_rad: Vec
    reciprocating_mass_kg: float
    crank_radius_m: float
    rod_ratio: float
    cylinder_axis_tilt_rad: float
    shaking_force_arm_m: float


@dataclass(frozen=True)
class DrivelineParams:
    inertia_crank_kg_m2: float
    inertia_dmf_primary_kg_m2: float
    inertia_dmf_secondary_kg_m2: float
    inertia_clutch_drum_kg_m2: float
    inertia_clutch1_disc_kg_m2: float
    inertia_clutch2_disc_kg_m2: float
    inertia_input_gear1_kg_m2: float
    inertia_input_gear2_kg_m2: float
    inertia_countershaft1_kg_m2: float
    inertia_countershaft2_kg_m2: float
    inertia_fd_pinion1_kg_m2: float
    inertia_fd_pinion2_kg_m2: float
    inertia_ring_gear_kg_m2: float
    inertia_differential_kg_m2: float
    inertia_hub_kg_m2: float
    k1_n_m_per_rad: float
    k3_n_m_per_rad: float
    k4_n_m_per_rad: float
    k5_n_m_per_rad: float
    k6_n_m_per_rad: float
    k7_n_m_per_rad: float
    k8_n_m_per_rad: float
    k9_n_m_per_rad: float
    k10_n_m_per_rad: float
    c10_n_m_s_per_rad: float
    shaft_damping_ratio: float
    dmf_stage_angles_rad: Vec
    dmf_stage_stiffness_n_m_per_rad: Vec
    dmf_damping_n_m_s_per_rad: float


@dataclass(frozen=True)
class ClutchParams:
    friction_surfaces: float
    inner_radius_m: float
    outer_radius_m: float
    mu_kinetic: float
    mu_static: float
    stribeck_speed_rad_per_s: float
    lock_slip_tolerance_rad_per_s: float
    breakaway_displacement_m: float


@dataclass(frozen=True)
class GearParams:
    ratios: Vec
    reverse_ratio: float
    final_drive1_ratio: float
    final_drive2_ratio: float
    pinion_teeth: Vec
    reverse_pinion_teeth: float
    final_drive_pinion_teeth: Vec
    center_distance_m: float
    ring_gear_base_radius_m: float
    pressure_angle_rad: float
    single_tooth_stiffness_n_per_m: float
    helix_angle_rad: float
    face_width_m: float
    final_drive_face_width_m: float
    mesh_harmonics: int
    mesh_damping_ratio: float


@dataclass(frozen=True)
class MountPointParams:
    position_m: Vec
    orientation_rad: Vec
    stiffness_n_per_m: Vec
    damping_n_s_per_m: Vec


@dataclass(frozen=True)
class MountParams:
    mass_kg: float
    inertia_xx_kg_m2: float
    inertia_yy_kg_m2: float
    inertia_zz_kg_m2: float
    inertia_xy_kg_m2: float
    inertia_yz_kg_m2: float
    inertia_zx_kg_m2: float
    crank_axis: str
    stiffness_scale: float
    damping_scale: float
    left: MountPointParams
    right: MountPointParams
    rear: MountPointParams


MOUNT_NAMES = ("left", "right", "rear")
"""The mount points of :class:`MountParams` (its fields of that name), in the model's order."""


@dataclass(frozen=True)
class VehicleParams:
    body_mass_kg: float
    wheel_radius_m: float
    tire_slip_damping_n_m_s_per_rad: float
    wheel_inertia_kg_m2: float
    drag_coefficient: float
    frontal_area_m2: float
    air_density_kg_per_m3: float
    rolling_resistance: float
    rolling_smoothing_speed_m_per_s: float
    grade_rad: float
    gravity_m_per_s2: float
    # tyre model (docs/model.md, "Tyre"): ``rigid`` = rolling without slip plus the lumped slip
    # damper on c_10; ``slip`` = the wheel is its own DOF, F_x = C_kappa kappa with the transient
    # slip sigma dkappa/dt + sqrt(v^2 + v_min^2) kappa = omega_w r_w - v. config/vehicle.yaml sets
    # them with their sources; these defaults serve a vehicle file that leaves them out.
    tyre_model: str = "rigid"
    # driven axle (both front tyres): 15 x the static front-axle load (0.6 x 1620 kg x 9.81 m/s^2
    # = 9.5 kN), Pacejka, Tyre and Vehicle Dynamics: C_kappa ~ 10-20 F_z for a passenger-car tyre
    tyre_slip_stiffness_n: float = 1.43e5
    # Pacejka: the longitudinal relaxation length is ~0.1-0.5 m at low speed; the middle value
    tyre_relaxation_length_m: float = 0.3
    # speed regularisation of |v| in the transient-slip equation (smooth at standstill)
    tyre_slip_min_speed_m_per_s: float = 0.1
    # share of wheel_inertia_kg_m2 (all four wheels, Table A1) on the slipping driven wheels: two
    # equal wheels of four; the other two roll without slip with the body
    driven_wheel_inertia_fraction: float = 0.5


@dataclass(frozen=True)
class SolverParams:
    step_s: float
    output_rate_hz: float


@dataclass(frozen=True)
class CosimParams:
    h_comm_s: float
    substep_s: float
    waveform_samples: int


@dataclass(frozen=True)
class InitialCondition:
    """Initial state of a scenario: ``rest`` (vehicle standing, engine idling, clutches open)
    or ``steady`` (steady driving, every spring pre-twisted, mounts pre-deflected)."""

    kind: str
    engine_speed_rpm: float = 750.0
    vehicle_speed_m_per_s: float = 0.0
    odd_gear: int = 1
    even_gear: int = 2
    active_clutch: int = 0


MAX_CLUTCH_FORCE_N = 20000.0
"""Largest clutch normal force [N] any runner applies: the driveline unit clamps a commanded force
to 0..MAX_CLUTCH_FORCE_N (docs/users.md), and the configuration check refuses a ``controller.*_force_n``
above it, so ``simulate`` and ``launch`` see the same forces (4.5 kN nominal clamp, ~4x margin)."""
TYRE_MODELS = ("rigid", "slip")
"""The values of ``vehicle.tyre_model``."""


@dataclass(frozen=True)
class ControllerParams:
    """Launch / shift controller settings (see :mod:`dct_mount_sim.control.shift_controller`).

    A negative ``*_start_s`` disables that phase.
    """

    launch_start_s: float = -1.0
    launch_target_rpm: float = 1800.0
    launch_ramp_s: float = 1.0
    launch_throttle_feedforward: float = 0.0
    launch_throttle_rise_s: float = 0.05
    clutch1_launch_force_n: float = 2450.0
    clutch_force_ramp_s: float = 0.35
    clutch_clamp_force_n: float = 4500.0
    clamp_ramp_s: float = 0.1
    # launch closing phase: clutch 1's clamp ramp starts when the measured slip (engine - disc speed)
    # falls below this, before the clutch locks; <= 0: the ramp starts at the lock (docs/model.md)
    lock_closing_slip_rad_per_s: float = 3.0
    speed_pid_kp: float = 0.005
    speed_pid_ki: float = 0.2
    speed_pid_kd: float = 0.0
    shift_start_s: float = -1.0
    shift_torque_phase_s: float = 0.2
    shift_end_s: float = 3.1
    shift_lock_margin_s: float = 0.05
    clutch2_shift_force_n: float = 2600.0
    shift_release_margin: float = 1.1
    # torque phase, once clutch 1 has broken away: the engine-speed target is at least the clutch 1
    # disc speed plus this, so the off-going clutch slips forward instead of sticking again; 0: hold
    # the engine speed of the shift start (docs/model.md)
    shift_release_slip_rad_per_s: float = 3.0
    tip_throttle_high: float = 0.6


@dataclass(frozen=True)
class DriverParams:
    """Pedal profile: piecewise-linear ``[[time_s, pedal 0..1], ...]``."""

    pedal: Mat = ((0.0, 0.0), (1.0e9, 0.0))


@dataclass(frozen=True)
class Scenario:
    name: str
    duration_s: float
    initial: InitialCondition
    controller: ControllerParams
    driver: DriverParams
    events: tuple[tuple[str, float, float], ...]


@dataclass(frozen=True)
class Config:
    """Everything one run needs: vehicle parameters, scenario, mount variant."""

    engine: EngineParams
    driveline: DrivelineParams
    clutch: ClutchParams
    gears: GearParams
    mount: MountParams
    vehicle: VehicleParams
    solver: SolverParams
    cosim: CosimParams
    scenario: Scenario
    mount_mode: str  # "6dof" or "rigid"
    sources: tuple[tuple[str, str], ...] = ()
