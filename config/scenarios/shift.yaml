# Paper section 3.2: the launch of start.yaml, then a 1->2 upshift from 2.5 s to 3.1 s:
# torque phase (clutch 1 releases while clutch 2 takes over), then inertia phase
# (engine speed pulled down to the clutch 2 speed with torque intervention); clutch 2 locks by 3.1 s.
base: base/launch.yaml  # initial state and launch controller (config/scenarios/base/launch.yaml)
name: shift
duration_s: 3.8
controller:
  shift_start_s: 2.5
  shift_torque_phase_s: 0.115757  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record, the fit and its command); fitted-geometry variant: 0.118048
  shift_end_s: 3.1
  shift_lock_margin_s: 0.125043  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record); fitted-geometry variant: 0.0333471
  clutch2_shift_force_n: 1640.61  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record); fitted-geometry variant: 1453.15
  shift_release_slip_rad_per_s: 3.0  # assumption: the off-going clutch is released with 3 rad/s of forward slip (docs/model.md, Clutches)
  shift_release_margin: 1.67433  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record); fitted-geometry variant: 1.09974
events:
  shift: [2.5, 3.1]
  after_shift: [3.1, 3.8]
