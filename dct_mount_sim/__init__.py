"""dct_mount_sim: DCT vehicle with a 6-DOF powertrain mounting system.

Sub-packages
------------
params   YAML parameter files -> frozen, unit-bearing dataclasses.
physics  Subsystem models (engine, DMF, clutches, gears, driveline chain, mounts, vehicle). No ROS.
control  Launch / shift controllers and scenario drivers. No ROS.
solvers  Fixed-step integrators and the monolithic solver.
cosim    Co-simulation units, the exchange (lockstep) rule and the in-process runner. No ROS.
ros      rclpy nodes: thin adapters around the cosim units, clock, recorder.
recording  MCAP (rosbag2 layout) writer, reader and replay.
studies  Sweeps, modal analysis, optimisation, calibration, plots, validation tables.
"""

__version__ = "0.1.0"
