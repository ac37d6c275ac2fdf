"""Topics the recorder records by default, with their message types.

Single place to change what ``dct_mount_sim.ros.recorder_node.Recorder`` subscribes to when
its ``topics`` parameter is not set, and the types it assumes for topics listed here when
its ``topic_types`` parameter is not set. Keys are fully qualified topic names, values are
``pkg/msg/Type`` names. Command topics carry ``sensor_msgs/msg/JointState`` (names =
command channels, ``position``/``velocity``/``effort`` = the commanded values).
"""

from __future__ import annotations

DEFAULT_TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/vehicle/jerk": "geometry_msgs/msg/Vector3Stamped",
    "/vehicle/accel": "geometry_msgs/msg/AccelStamped",
    "/mount/left/wrench": "geometry_msgs/msg/WrenchStamped",
    "/mount/right/wrench": "geometry_msgs/msg/WrenchStamped",
    "/mount/rear/wrench": "geometry_msgs/msg/WrenchStamped",
    "/mount/total_wrench": "geometry_msgs/msg/WrenchStamped",
    "/engine/torque": "sensor_msgs/msg/JointState",
    "/dct/clutch_states": "sensor_msgs/msg/JointState",
    "/driveline/joint_states": "sensor_msgs/msg/JointState",
    "/dct/clutch_command": "sensor_msgs/msg/JointState",
    "/dct/gear_command": "sensor_msgs/msg/JointState",
    "/engine/torque_request": "sensor_msgs/msg/JointState",
    "/sim/status": "diagnostic_msgs/msg/DiagnosticArray",
}
