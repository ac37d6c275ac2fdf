# Launch from rest in first gear, shared by the start and shift scenarios (`base: base/launch.yaml`):
# engine at idle; from launch_start_s a PID makes the engine speed follow a ramp to the launch
# target while clutch 1 engages. Not a scenario of its own (no name, duration or events).
initial:
  kind: rest
  engine_speed_rpm: 750.0
  odd_gear: 1
  even_gear: 2
controller:
  launch_start_s: 0.5
  launch_target_rpm: 1800.0
  launch_ramp_s: 1.57496  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record, the fit and its command); fitted-geometry variant: 1.46331
  clutch1_launch_force_n: 2191.19  # calibrated on the default mount layout with the mesh ripple (docs/studies.md, Calibration record); fitted-geometry variant: 2181.03
  clutch_force_ramp_s: 0.655184  # calibrated on the default mount layout with the mesh ripple, searched from 0.5 s, the shortest ramp at which the co-simulation agrees with the monolithic run within 5 % (docs/studies.md, Calibration record); fitted-geometry variant: 0.648215
  clutch_clamp_force_n: 4500.0
  clamp_ramp_s: 0.02
  lock_closing_slip_rad_per_s: 3.0  # assumption: clamp ramp starts below 3 rad/s (29 rpm) of slip, before the lock (docs/model.md, Clutches)
  speed_pid_kp: 0.005  # assumption: low enough that the throttle does not limit-cycle at h_comm 0.5 ms (0.02 does; docs/cosim.md)
  speed_pid_ki: 0.2
  speed_pid_kd: 0.0
