"""ROS 2 (rclpy) node set of the simulator: lockstep co-simulation over topics.

Modules: :mod:`.topics` (topic table), :mod:`.backend` (config and units), :mod:`.lockstep`
(participant / clock logic and the wait loop), :mod:`.nodes` (one node per unit plus
``sim_clock``), :mod:`.single_process` (all nodes in one process). Physics lives in
``dct_mount_sim.cosim`` and never imports rclpy; these modules only convert and step.
"""
