# FITTED mount geometry (variant of config/vehicle.yaml). Select with
#   dct-mount-sim COMMAND --vehicle-config config/variants/paper_fit_geometry.yaml
# The mount positions and orientations below were fitted to the paper's launch jerk by a
# geometry search (tools/mount_geometry_search_bounded.py; docs/studies.md, Calibration record, fitted-geometry variant).
# They fail the layout plausibility checks of `dct-mount-sim modes` (upper mounts 0.45 m above
# the centre of mass, axes 45-46 deg off the vehicle axes, torque rod 58 deg off X, highest mode
# 28.3 Hz above idle firing): kept to reproduce the paper's headline numbers, not as a plausible
# layout. The scenario files carry the controller keys calibrated on the plausible default layout;
# this geometry was calibrated with the controller keys given by --set in the command of its
# validation table, docs/validation_paper_fit.md (the command is in that file's header).
# Vehicle parameters of dct_mount_sim. SI units, the unit in every key name.
# Each entry: {value: ..., source: ...}. "Table A1/A2" = the paper's appendix tables;
# "assumption" = chosen here, reason in docs/model.md; "calibrated" = set by
# `dct-mount-sim calibrate` (provenance in docs/validation.md).
engine:
  idle_speed_rpm: {value: 750.0, source: "assumption: typical 4-cylinder idle (docs/model.md, Values from public sources: 750 rpm)"}
  map_throttle: {value: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], source: "assumption: throttle breakpoints (-)"}
  map_speed_rpm: {value: [0.0, 600.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 5000.0, 6500.0], source: "assumption"}
  map_torque_n_m:
    value:
      - [-10.0, -12.0, -14.0, -16.0, -18.0, -22.0, -27.0, -33.0, -42.0]
      - [30.0, 35.0, 40.0, 42.0, 42.0, 38.0, 30.0, 20.0, 5.0]
      - [60.0, 75.0, 90.0, 100.0, 105.0, 100.0, 90.0, 75.0, 50.0]
      - [90.0, 110.0, 135.0, 155.0, 165.0, 160.0, 150.0, 130.0, 95.0]
      - [110.0, 135.0, 170.0, 200.0, 215.0, 215.0, 205.0, 185.0, 140.0]
      - [120.0, 150.0, 190.0, 230.0, 250.0, 250.0, 240.0, 220.0, 170.0]
    source: "assumption: mean-torque map of a 1.8 L turbo four-cylinder, rows = map_throttle, cols = map_speed_rpm"
  harmonic_orders: {value: [2.0, 4.0, 6.0], source: "paper eq. (1); four-cylinder firing orders"}
  harmonic_amplitudes: {value: [1.03612, 0.4, 0.15], source: "relative to the indicated torque (net map torque minus the closed-throttle row; docs/model.md, Engine); order 2 from the launch fit of this geometry (docs/studies.md, Calibration record, fitted-geometry variant; fitted with the harmonics taken relative to the net torque); orders 4, 6 assumption"}
  harmonic_phases_rad: {value: [0.0, 0.0, 0.0], source: "assumption"}
  reciprocating_mass_kg: {value: 0.55, source: "assumption: piston, pin and rod share per cylinder"}
  crank_radius_m: {value: 0.0435, source: "public sources (docs/model.md, Values from public sources): 43-44 mm for a 1.8 L four-cylinder"}
  rod_ratio: {value: 0.30, source: "public sources (docs/model.md, Values from public sources): r/l 0.28-0.33"}
  cylinder_axis_tilt_rad: {value: 0.0, source: "assumption: upright cylinders (paper's installation angle theta)"}
  shaking_force_arm_m: {value: 0.10, source: "assumption: paper's A, cylinders 2-3 centre to powertrain CG along the crank axis"}

driveline:
  inertia_crank_kg_m2: {value: 0.03, source: "Table A1 I_e"}
  inertia_dmf_primary_kg_m2: {value: 0.075, source: "Table A1 I_f1"}
  inertia_dmf_secondary_kg_m2: {value: 0.075, source: "Table A1 I_f2"}
  inertia_clutch_drum_kg_m2: {value: 0.01, source: "Table A1 I_d"}
  inertia_clutch1_disc_kg_m2: {value: 0.0072, source: "Table A1 I_c1"}
  inertia_clutch2_disc_kg_m2: {value: 0.0125, source: "Table A1 I_c2"}
  inertia_input_gear1_kg_m2: {value: 0.0006, source: "Table A1 I_g1"}
  inertia_input_gear2_kg_m2: {value: 0.0013, source: "Table A1 I_g2"}
  inertia_countershaft1_kg_m2: {value: 0.005, source: "Table A1 I_p1"}
  inertia_countershaft2_kg_m2: {value: 0.005, source: "Table A1 I_p2"}
  inertia_fd_pinion1_kg_m2: {value: 0.0028, source: "Table A1 I_fd1"}
  inertia_fd_pinion2_kg_m2: {value: 0.16, source: "Table A1 I_fd2 (flagged in docs/model.md, Reading the paper: equals I_diff, maybe a typo)"}
  inertia_ring_gear_kg_m2: {value: 0.0009, source: "Table A1 I_fd3"}
  inertia_differential_kg_m2: {value: 0.16, source: "Table A1 I_diff"}
  inertia_hub_kg_m2: {value: 0.6992, source: "Table A1 I_h"}
  k1_n_m_per_rad: {value: 95000.0, source: "Table A1 k_1 crank-DMF primary"}
  k3_n_m_per_rad: {value: 200000.0, source: "Table A1 k_3 DMF secondary-clutch drum"}
  k4_n_m_per_rad: {value: 200000.0, source: "Table A1 k_4 clutch 1 disc-input gear 1"}
  k5_n_m_per_rad: {value: 870000.0, source: "Table A1 k_5 clutch 2 disc-input gear 2"}
  k6_n_m_per_rad: {value: 560000.0, source: "Table A1 k_6 countershaft 1-final drive pinion 1"}
  k7_n_m_per_rad: {value: 470000.0, source: "Table A1 k_7 countershaft 2-final drive pinion 2"}
  k8_n_m_per_rad: {value: 165000.0, source: "Table A1 k_8 ring gear-differential"}
  k9_n_m_per_rad: {value: 165000.0, source: "Table A1 k_9 differential-hub"}
  k10_n_m_per_rad: {value: 40000.0, source: "Table A1 k_10 half shaft"}
  c10_n_m_s_per_rad: {value: 4.0, source: "Table A1 c_10 half shaft"}
  shaft_damping_ratio: {value: 0.02, source: "assumption: paper gives no damping for k1, k3-k9"}
  dmf_stage_angles_rad: {value: [0.2, 0.65], source: "assumption: Fig. 1b stage limits (paper gives no numbers)"}
  dmf_stage_stiffness_n_m_per_rad: {value: [200.0, 600.0, 20000.0], source: "Table A1 k_2 = 200 for the first stage; the second stage and the stop assumed"}
  dmf_damping_n_m_s_per_rad: {value: 0.01, source: "Table A1 c_2 (flagged in docs/model.md, Reading the paper: very small)"}

clutch:
  friction_surfaces: {value: 2.0, source: "assumption: one plate per dry clutch"}
  inner_radius_m: {value: 0.075, source: "assumption"}
  outer_radius_m: {value: 0.115, source: "assumption"}
  mu_kinetic: {value: 0.30, source: "public sources (docs/model.md, Values from public sources): MathWorks DCT example 0.30"}
  mu_static: {value: 0.31, source: "public sources (docs/model.md, Values from public sources): MathWorks DCT example 0.31"}
  stribeck_speed_rad_per_s: {value: 5.0, source: "assumption: slip speed at which mu falls from static to kinetic"}
  lock_slip_tolerance_rad_per_s: {value: 0.01, source: "assumption: numerical lock threshold"}
  breakaway_displacement_m: {value: 5.0e-6, source: "public sources: pre-sliding displacement of dry friction contacts 1-10 um (Armstrong-Helouvry, Dupont, Canudas de Wit, Automatica 30(7), 1994); relative motion at the friction radius a locked clutch takes before it breaks away (docs/model.md, Clutches)"}

gears:
  ratios: {value: [4.214, 3.105, 1.724, 1.268, 1.27, 1.049, 0.891], source: "Table A1 i_1..i_7"}
  reverse_ratio: {value: 3.227, source: "Table A1 i_R"}
  final_drive1_ratio: {value: 3.944, source: "Table A1 i_a1 (odd gears)"}
  final_drive2_ratio: {value: 3.227, source: "Table A1 i_a2 (even gears)"}
  pinion_teeth: {value: [13.0, 17.0, 23.0, 29.0, 29.0, 33.0, 36.0], source: "assumption: driving-gear tooth counts per gear"}
  reverse_pinion_teeth: {value: 15.0, source: "assumption"}
  final_drive_pinion_teeth: {value: [16.0, 19.0], source: "assumption"}
  center_distance_m: {value: 0.075, source: "assumption: input-countershaft centre distance"}
  ring_gear_base_radius_m: {value: 0.08, source: "assumption"}
  pressure_angle_rad: {value: 0.349066, source: "assumption: 20 deg transverse pressure angle (base radius = pitch radius x cos)"}
  single_tooth_stiffness_n_per_m: {value: 1.0e+8, source: "public sources (docs/model.md, Values from public sources): 1e8-3e8 N/m (ISO 6336); low end keeps the fastest mesh mode explicit-integrable"}
  helix_angle_rad: {value: 0.436332, source: "assumption: 25 deg, inside the 20-35 deg of passenger-car transmission gears (Naunheimer et al., Automotive Transmissions, 2nd ed. 2011, gear design); with the face widths it gives the contact and overlap ratios of every pair (docs/model.md, Gears); 0 = the paper's spur gears"}
  face_width_m: {value: 0.020, source: "assumption: shifting-gear face width of a compact passenger-car DCT (15-25 mm)"}
  final_drive_face_width_m: {value: 0.025, source: "assumption: final-drive face width, wider than the shifting gears for the higher torque"}
  mesh_harmonics: {value: 0, source: "assumption: the constant mean stiffness of eq. (9) this geometry was calibrated with (the default configuration keeps the ripple, 3 terms; docs/model.md, Gears)"}
  mesh_damping_ratio: {value: 0.03, source: "public sources: gear-mesh damping ratios 0.03-0.17 (Kasuba and Evans 1981), the low end: on each mesh's mode in the assembled chain (docs/model.md, Gears); 0.05 needs solver steps below 6.5e-6 s (the damped ring gear)"}

mount:
  mass_kg: {value: 253.0, source: "Table A1 m_p"}
  inertia_xx_kg_m2: {value: 16.712, source: "Table A2"}
  inertia_yy_kg_m2: {value: 7.717, source: "Table A2"}
  inertia_zz_kg_m2: {value: 14.829, source: "Table A2"}
  inertia_xy_kg_m2: {value: -1.026, source: "Table A2"}
  inertia_yz_kg_m2: {value: 3.209, source: "Table A2"}
  inertia_zx_kg_m2: {value: -1.482, source: "Table A2"}
  crank_axis: {value: "y", source: "assumption: transverse front-drive DCT (two final drives), see docs/model.md"}
  stiffness_scale: {value: 1.0, source: "study key: scales every mount stiffness (Fig. 9)"}
  damping_scale: {value: 1.0, source: "study key: scales every mount damping (Fig. 9)"}
  left:
    position_m: {value: [-0.244, 0.316, 0.448], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    orientation_rad: {value: [0.000, -0.286, 1.515], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    stiffness_n_per_m: {value: [130000.0, 530000.0, 400000.0], source: "Table A2 (N/mm x 1000)"}
    damping_n_s_per_m: {value: [400.0, 600.0, 500.0], source: "assumption"}
  right:
    position_m: {value: [0.209, -0.340, 0.445], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    orientation_rad: {value: [0.000, -0.701, 0.397], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    stiffness_n_per_m: {value: [150000.0, 150000.0, 180000.0], source: "Table A2 (N/mm x 1000)"}
    damping_n_s_per_m: {value: [400.0, 300.0, 400.0], source: "assumption"}
  rear:
    position_m: {value: [-0.413, -0.069, -0.407], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    orientation_rad: {value: [0.000, 0.796, 0.721], source: "fitted to the paper's jerk figures (tools/mount_geometry_search_bounded.py 32 4 33; docs/studies.md, Calibration record, fitted-geometry variant)"}
    stiffness_n_per_m: {value: [190000.0, 10000.0, 10000.0], source: "Table A2 (N/mm x 1000)"}
    damping_n_s_per_m: {value: [500.0, 50.0, 50.0], source: "assumption"}

vehicle:
  body_mass_kg: {value: 1620.0, source: "Table A1 m_v"}
  wheel_radius_m: {value: 0.35, source: "Table A1 r_w"}
  tire_slip_damping_n_m_s_per_rad: {value: 120.0, source: "assumption: tyre longitudinal-slip damping lumped in parallel with c_10; gives the locked-driveline shuffle mode about 5 % damping (docs/model.md)"}
  wheel_inertia_kg_m2: {value: 4.0, source: "derived: Table A1 I_v - m_v r_w^2 = 202.45 - 198.45"}
  drag_coefficient: {value: 0.328, source: "Table A1 C_D"}
  frontal_area_m2: {value: 2.12, source: "Table A1 A"}
  air_density_kg_per_m3: {value: 1.2, source: "assumption"}
  rolling_resistance: {value: 0.01, source: "public sources (docs/model.md, Values from public sources)"}
  rolling_smoothing_speed_m_per_s: {value: 0.05, source: "assumption: tanh smoothing of sign(v)"}
  grade_rad: {value: 0.0, source: "assumption: level road"}
  gravity_m_per_s2: {value: 9.81, source: "constant"}

solver:
  step_s: {value: 1.0e-5, source: "monolithic RK4 step: convergence study, docs/solver.md (benchmarks/convergence.py: 2e-5 s is 4.8 % off a 1e-6 s run in the rigid shift, 1e-5 s below 0.001 %)"}
  output_rate_hz: {value: 1000.0, source: "CSV/metrics sample rate"}

cosim:
  h_comm_s: {value: 1.0e-3, source: "default communication step"}
  substep_s: {value: 1.0e-5, source: "RK4 sub-step inside each co-simulation unit / node: convergence study, docs/solver.md (0.005 % of a 1e-6 s run)"}
  waveform_samples: {value: 21, source: "samples per window of waveform ports"}
