"""One table of every ROS topic of the node set: name, message type, publisher, QoS.

Two kinds of topic exist (``docs/interfaces.md`` documents both):

* **Port topics** carry the output ports of one co-simulation unit per tick, losslessly, as a
  ``sensor_msgs/msg/JointState`` whose ``header.stamp`` is the tick time ``k * h_comm_s``
  and whose ``position`` (or ``effort``, see :class:`OutputTopic.field`) is the float64
  vector. They are the lockstep data path (:mod:`dct_mount_sim.ros.lockstep`). Each unit
  publishes one *bundle* ``/cosim/<unit>/outputs`` (all its ports concatenated in declared
  order: one publication per tick instead of one per port), except the three command ports of
  the shift controller, which go on the human-readable command topics ``/dct/clutch_command``,
  ``/dct/gear_command`` and ``/engine/torque_request`` so an external controller speaks plain,
  named JointState messages.
* **Human-facing topics** (``/vehicle/jerk``, ``/mount/left/wrench``, ...) re-publish unit
  outputs with standard physical message types, stamped with the same tick time, for viewers
  and for the recorder. Names agree with ``dct_mount_sim.recording.topics.DEFAULT_TOPICS``.

This module imports no rclpy at import time (QoS profiles are built by functions), so the
launcher and the docs can use the table without a ROS installation.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..cosim.ports import JOINT_NAMES

COSIM_PREFIX = "/cosim"
"""Namespace of the internal port topics: ``/cosim/<unit>/<port>``."""

CLOCK_TOPIC = "/clock"
STATUS_TOPIC = "/sim/status"
PROGRESS_TOPIC = "/sim/progress"
COMFORT_TOPIC = "/vehicle/comfort"  # the optional comfort node's DiagnosticArray (launch --comfort)
"""Participants' heartbeat to sim_clock: JointState, name [participant], stamp = tick time."""
FEED_TOPIC = "/sim/recorder_feed"
"""The recorder's feed: each participant node publishes one message per burst carrying all its
held human-facing messages (:mod:`dct_mount_sim.ros.cdr` ``encode_feed``); not recorded itself."""

#: Type names (``pkg/msg/Type``) used in the tables below.
JOINT_STATE = "sensor_msgs/msg/JointState"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
ACCEL_STAMPED = "geometry_msgs/msg/AccelStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
UINT8_MULTI_ARRAY = "std_msgs/msg/UInt8MultiArray"

VEHICLE_FRAME = "vehicle"
"""Body-fixed frame of the vehicle: X forward, Y left, Z up (metres)."""
ODOM_FRAME = "odom"
"""Road-fixed frame: the vehicle starts at its origin and moves along +X."""
POWERTRAIN_FRAME = "powertrain"
"""Powertrain frame: coincides with ``vehicle`` when the mount is at rest."""


@dataclass(frozen=True)
class OutputTopic:
    """One topic carrying one or more output ports of one unit, every tick.

    Attributes
    ----------
    key : str
        Parameter-friendly key (nodes declare ``topics.<key>``): ``<unit>_outputs`` for a
        bundle, the port name for a command topic.
    topic : str
        Default fully qualified topic name.
    unit : str
        Producing unit.
    ports : tuple of (str, int, int)
        ``(port, offset, size)``: the port's slice of the carried float64 vector.
    field : str
        JointState array carrying the vector: ``"position"`` or ``"effort"``.
    names : tuple of str
        ``JointState.name`` entries sent (empty for bundles).
    """

    key: str
    topic: str
    unit: str
    ports: tuple[tuple[str, int, int], ...]
    field: str = "position"
    names: tuple[str, ...] = ()
    specs: tuple = ()
    """The carried ports' :class:`~dct_mount_sim.cosim.unit.PortSpec` s (field declarations)."""

    @property
    def size(self) -> int:
        return sum(size for _p, _o, size in self.ports)

    def spec(self, port: str):
        """PortSpec of the carried port ``port`` (KeyError naming the topic if not carried)."""
        for s in self.specs:
            if s.name == port:
                return s
        raise KeyError(f"{self.topic}: carries no port '{port}' (ports: {', '.join(p for p, _o, _s in self.ports)})")

    def slice(self, port: str, field: str | None = None) -> slice:
        """Slice of port ``port`` (or of its field ``field``) in the carried vector."""
        off = next((o for p, o, _s in self.ports if p == port), None)
        if off is None:
            raise KeyError(f"{self.topic}: carries no port '{port}'")
        if field is None:
            size = next(z for p, _o, z in self.ports if p == port)
            return slice(off, off + size)
        fs = self.spec(port).slice(field)
        return slice(off + fs.start, off + fs.stop)

    def fields(self) -> list[tuple[str, str, int, int, str]]:
        """Every field of the carried vector: (port, field, offset, size, unit), in order."""
        out = []
        for spec, (_p, off, _z) in zip(self.specs, self.ports, strict=True):
            for fname, (o, size, unit) in spec.layout().items():
                out.append((spec.name, fname, off + o, size, unit))
        return out


#: Output ports published on their own, human-readable command topic: (unit, port) -> (topic,
#: field, names). Every other output port travels in its unit's bundle ``/cosim/<unit>/outputs``.
COMMAND_PORTS: dict[tuple[str, str], tuple[str, str, tuple[str, ...]]] = {
    ("shift_controller", "clutch_command"): ("/dct/clutch_command", "effort", ("clutch1", "clutch2")),
    ("shift_controller", "gear_command"): ("/dct/gear_command", "position", ("odd", "even")),
    ("shift_controller", "throttle_command"): ("/engine/torque_request", "position", ("throttle",)),
}


def output_topics(unit: str, outputs) -> list[OutputTopic]:
    """Topics of unit ``unit`` whose output ports are ``outputs`` (PortSpec sequence).

    Command ports (:data:`COMMAND_PORTS`) get their own topic; all other ports, in declared
    order, form one bundle ``/cosim/<unit>/outputs`` (``position`` = concatenation).
    """
    out, bundle, specs, offset = [], [], [], 0
    for spec in outputs:
        cmd = COMMAND_PORTS.get((unit, spec.name))
        if cmd:
            out.append(OutputTopic(spec.name, cmd[0], unit, ((spec.name, 0, spec.size),), cmd[1], cmd[2], (spec,)))
        else:
            bundle.append((spec.name, offset, spec.size))
            specs.append(spec)
            offset += spec.size
    if bundle:
        out.insert(0, OutputTopic(f"{unit}_outputs", f"{COSIM_PREFIX}/{unit}/outputs", unit, tuple(bundle),
                                  specs=tuple(specs)))
    return out


def port_table(units: dict) -> dict[str, OutputTopic]:
    """Port name -> the :class:`OutputTopic` carrying it, for all units of a topology."""
    table = {}
    for uname, unit in units.items():
        for ot in output_topics(uname, unit.outputs):
            for port, _o, _s in ot.ports:
                table[port] = ot
    return table


@dataclass(frozen=True)
class HumanTopic:
    """A human-facing topic: a physical re-publication of unit outputs."""

    key: str
    """Parameter-friendly key; the publishing node declares ``topics.<key>``."""
    topic: str
    type_name: str
    unit: str
    """Unit (and so node) whose outputs feed it."""
    description: str
    """Content with units (also the ``topics.<key>`` parameter description and the docs table)."""
    frame: str = ""
    """``header.frame_id`` (and ``child_frame_id`` after a comma) or empty."""


HUMAN_TOPICS: tuple[HumanTopic, ...] = (
    HumanTopic("vehicle_jerk", "/vehicle/jerk", VECTOR3_STAMPED, "mount_vehicle",
               "vector.x = longitudinal jerk (m/s^3)", VEHICLE_FRAME),
    HumanTopic("vehicle_accel", "/vehicle/accel", ACCEL_STAMPED, "mount_vehicle",
               "accel.linear.x = longitudinal acceleration (m/s^2)", VEHICLE_FRAME),
    HumanTopic("vehicle_odom", "/vehicle/odom", ODOMETRY, "mount_vehicle",
               "pose.pose.position.x = distance travelled (m), twist.twist.linear.x = speed (m/s), identity "
               "orientation, zero covariance", f"{ODOM_FRAME}, child {VEHICLE_FRAME}"),
    HumanTopic("powertrain_odom", "/powertrain/odom", ODOMETRY, "mount_vehicle",
               "powertrain pose relative to the body: position (m), orientation from roll/pitch/yaw (rad, "
               "R = Rz*Ry*Rx), twist linear (m/s) / angular (rad/s)", f"{VEHICLE_FRAME}, child {POWERTRAIN_FRAME}"),
    HumanTopic("mount_left_wrench", "/mount/left/wrench", WRENCH_STAMPED, "mount_vehicle",
               "wrench.force of the left mount on the body (N); torque zero", VEHICLE_FRAME),
    HumanTopic("mount_right_wrench", "/mount/right/wrench", WRENCH_STAMPED, "mount_vehicle",
               "wrench.force of the right mount on the body (N); torque zero", VEHICLE_FRAME),
    HumanTopic("mount_rear_wrench", "/mount/rear/wrench", WRENCH_STAMPED, "mount_vehicle",
               "wrench.force of the rear (torque-roll) mount on the body (N); torque zero", VEHICLE_FRAME),
    HumanTopic("mount_total_wrench", "/mount/total_wrench", WRENCH_STAMPED, "mount_vehicle",
               "total force (N) and moment (N*m) of the mounts on the body about the vehicle origin",
               VEHICLE_FRAME),
    HumanTopic("engine_torque", "/engine/torque", JOINT_STATE, "engine",
               "name [engine, engine_mean]; velocity = engine speed (rad/s, twice); effort = [instantaneous "
               "torque, cycle-mean torque] (N*m); position empty"),
    HumanTopic("driveline_joint_states", "/driveline/joint_states", JOINT_STATE, "driveline",
               f"name = the 15 driveline inertias ({', '.join(JOINT_NAMES)}); position rad, velocity rad/s, "
               "effort = angular acceleration rad/s^2 (not a torque)"),
    HumanTopic("dct_clutch_states", "/dct/clutch_states", JOINT_STATE, "driveline",
               "name [clutch1, clutch2]; position = locked 0/1, velocity = slip (rad/s), effort = transmitted "
               "torque (N*m)"),
)

HUMAN_BY_KEY = {h.key: h for h in HUMAN_TOPICS}


def human_topics_of(unit: str) -> tuple[HumanTopic, ...]:
    """Human-facing topics published by the node of ``unit``."""
    return tuple(h for h in HUMAN_TOPICS if h.unit == unit)


def recorded_topics() -> dict[str, str]:
    """Topic -> type the launcher asks the recorder for: every published topic but ``/cosim/*``.

    Includes ``/clock``, ``/sim/status``, the command topics and all human-facing topics.
    """
    out = {CLOCK_TOPIC: CLOCK}
    for h in HUMAN_TOPICS:
        out[h.topic] = h.type_name
    for topic, _field, _names in COMMAND_PORTS.values():
        out[topic] = JOINT_STATE
    out[STATUS_TOPIC] = DIAGNOSTIC_ARRAY
    return out


# QoS -----------------------------------------------------------------------------------------
PORT_QOS_DEPTH = 1000
"""History depth of port topics (ticks). Must exceed twice the lockstep lead."""
HUMAN_QOS_DEPTH = 1000
MAX_HUMAN_BURST_TICKS = HUMAN_QOS_DEPTH // 20
"""Largest ``human_burst_ticks``: a held burst (up to 20 human messages per tick of a node) must
fit the subscribers' keep-last history."""
DEFAULT_LEAD_TICKS = 100
"""Default ``lead_ticks`` (node parameter, launcher, ``launch --lead-ticks``; docs/lockstep.md)."""
DEFAULT_CLOCK_PERIOD_TICKS = 25
"""Default ``clock_period_ticks`` (node parameter, launcher, ``launch --clock-period-ticks``)."""


def port_qos():
    """QoS of port topics: reliable, transient-local, keep-last :data:`PORT_QOS_DEPTH`.

    Transient-local lets a consumer that matches late still receive the initial outputs
    (stamp 0) and any tick published before discovery completed; reliable + deep history
    means no tick is dropped while the lead bound holds.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PORT_QOS_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def human_qos():
    """QoS of human-facing topics: reliable, volatile, keep-last :data:`HUMAN_QOS_DEPTH`."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HUMAN_QOS_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


FEED_QOS_DEPTH = 100
"""History depth of the recorder feed (messages; each carries a whole burst)."""


def feed_qos():
    """QoS of the recorder feed: reliable, volatile, keep-last :data:`FEED_QOS_DEPTH`."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=FEED_QOS_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def clock_pub_qos():
    """QoS of the ``/clock`` publisher: reliable keep-last 10 (reaches best-effort TimeSources)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


def clock_grant_qos():
    """QoS of the participants' own ``/clock`` subscription (the lockstep grant): reliable depth 10."""
    return clock_pub_qos()


def progress_qos():
    """QoS of ``/sim/progress``: reliable, transient-local, keep-last 100."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def status_qos():
    """QoS of ``/sim/status``: reliable keep-last 10, volatile."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


def message_class(type_name: str):
    """Python class of ``pkg/msg/Type`` (imports ``pkg.msg``); ValueError if unknown."""
    import importlib

    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"message type: expected pkg/msg/Type, got '{type_name}'")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type: unknown type '{type_name}'") from None
