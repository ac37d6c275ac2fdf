# Real-time pacing: sim_clock holds /clock to wall time (rtf 1.0) and reports overruns on
# /sim/status. Combine with node_set.yaml: --params-file config/ros/node_set.yaml
# --params-file config/ros/realtime.yaml
/sim_clock:
  ros__parameters:
    rtf: 1.0
