"""The synthetic vehicle of the measurement tests: the simulator itself with known, changed parameters."""

DURATION = "scenario.duration_s=1.6"
VEHICLE_SET = ["mount.stiffness_scale=1.3", "controller.launch_ramp_s=1.2"]
"""The "vehicle": the known parameters a calibration has to find."""
OFFSET_S = 1.237
"""Logger time of the scenario's t = 0."""
