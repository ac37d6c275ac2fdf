# Parameters of the ROS node set (see docs/interfaces.md). Use with any node or with the
# single-process runner:
#   python -m dct_mount_sim.ros.nodes.engine_node --ros-args --params-file config/ros/node_set.yaml
#   python -m dct_mount_sim.ros.single_process --ros-args --params-file config/ros/node_set.yaml
# The launcher (dct-mount-sim launch) writes its own file per run, whose config_file names the
# configuration it resolved (<run dir>/config.resolved.yaml) instead of scenario, set, ...
/**:
  ros__parameters:
    use_sim_time: true
    scenario: start            # config/scenarios/start.yaml
    vehicle_config: ""         # "" = config/vehicle.yaml
    no_mount: false
    h_comm_s: 0.0              # s; 0 = cosim.h_comm_s of the config (1 ms)
    timeout_s: 10.0            # wall s without lockstep progress before failing
    lead_ticks: 50             # ticks a participant may run ahead of /clock (1 = clock-gated)
    clock_period_ticks: 10     # /clock and /sim/progress every N ticks
    loop: waitset
    # set: ["scenario.duration_s=1.0"]   # KEY=VALUE overrides

/sim_clock:
  ros__parameters:
    rtf: 0.0                   # 1.0 = wall real time, 0 = free-running
    status_period_s: 0.5

/engine:
  ros__parameters:
    human_period_ticks: 1
    human_topics: auto

/driveline:
  ros__parameters:
    human_period_ticks: 1
    human_topics: auto

/mount_vehicle:
  ros__parameters:
    human_period_ticks: 1
    human_topics: auto
    results_dir: ""            # set to write mount_vehicle.npz (jerk series for metrics)
