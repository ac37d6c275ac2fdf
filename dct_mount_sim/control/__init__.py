"""Controllers and scenario drivers (plain Python, discrete time; no ROS)."""
