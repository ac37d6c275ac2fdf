"""One rclpy node per co-simulation unit, plus ``sim_clock``; run as ``python -m`` modules.

``engine_node``, ``driveline_node``, ``mount_vehicle_node``, ``shift_controller_node``,
``driver_node`` (participants) and ``sim_clock_node``. Each has ``main(args=None)``.
:data:`NODE_MODULES` names the module of every node of the node set, the optional
``recorder`` and ``comfort`` nodes included.
"""

NODE_MODULES = {
    "engine": "dct_mount_sim.ros.nodes.engine_node",
    "driveline": "dct_mount_sim.ros.nodes.driveline_node",
    "mount_vehicle": "dct_mount_sim.ros.nodes.mount_vehicle_node",
    "shift_controller": "dct_mount_sim.ros.nodes.shift_controller_node",
    "driver": "dct_mount_sim.ros.nodes.driver_node",
    "sim_clock": "dct_mount_sim.ros.nodes.sim_clock_node",
    "recorder": "dct_mount_sim.ros.recorder_driver",
    "comfort": "dct_mount_sim.ros.nodes.comfort_node",
}
"""Node name -> module run as ``python -m MODULE``."""
