# Paper section 3.3: steady in second gear, engine torque step up at 3.0 s (tip-in)
# and back down at 4.5 s (tip-out). The solver starts from the steady state.
name: tip_in_out
duration_s: 6.0
initial:
  kind: steady
  vehicle_speed_m_per_s: 7.3
  odd_gear: 3
  even_gear: 2
  active_clutch: 2
controller:
  clutch_clamp_force_n: 4500.0
  shift_start_s: -1.0
  tip_throttle_high: 0.35
driver:
  # pedal step with a 0.15 s rise/fall (the torque build-up of the intake manifold, not modelled)
  pedal: [[0.0, 0.0], [3.0, 0.0], [3.15, 1.0], [4.5, 1.0], [4.65, 0.0], [10.0, 0.0]]
events:
  tip_in: [3.0, 4.5]
  tip_out: [4.5, 6.0]
