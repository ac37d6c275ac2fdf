"""Fixtures of the recording tests: ROS isolation and sample messages."""

from __future__ import annotations

import itertools
import os

import pytest

_domain_counter = itertools.count()


def next_domain_id() -> int:
    """A ROS domain id in 60..99, different for each call in this process."""
    return 60 + (os.getpid() + next(_domain_counter)) % 40


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """Own ROS_DOMAIN_ID for the test (set before any rclpy.init), localhost discovery."""
    domain = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@pytest.fixture
def ros_context(ros_domain):
    """An initialised rclpy Context on the test's domain; shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def sample_messages():
    """(topic, type_name, message, log_time_ns) tuples of several types, in log-time order."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    out = []
    for i in range(5):
        t = 1_000_000_000 + i * 10_000_000  # 1.00 s, 1.01 s, ...
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(t, 1_000_000_000)
        out.append(("/clock", "rosgraph_msgs/msg/Clock", clock, t))
        jerk = Vector3Stamped()
        jerk.header.stamp = clock.clock
        jerk.header.frame_id = "vehicle"
        jerk.vector.x, jerk.vector.y, jerk.vector.z = 0.5 * i, -1.25 * i, 3.0
        out.append(("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped", jerk, t + 1))
        w = WrenchStamped()
        w.header.stamp = clock.clock
        w.header.frame_id = "mount_left"
        w.wrench.force.z = 1000.0 + i
        w.wrench.torque.x = -2.5 * i
        out.append(("/mount/left/wrench", "geometry_msgs/msg/WrenchStamped", w, t + 2))
        js = JointState()
        js.header.stamp = clock.clock
        js.name = ["engine", "clutch1", "clutch2"]
        js.position = [float(i), 2.0 * i, 3.0 * i]
        js.velocity = [100.0 + i, 50.0, 25.0]
        js.effort = [150.0, -1.0 * i, 0.0]
        out.append(("/driveline/joint_states", "sensor_msgs/msg/JointState", js, t + 3))
    acc = AccelStamped()
    acc.accel.linear.x = 2.75
    out.append(("/vehicle/accel", "geometry_msgs/msg/AccelStamped", acc, 1_050_000_000))
    diag = DiagnosticArray()
    st = DiagnosticStatus(level=DiagnosticStatus.WARN, name="sim", message="slow",
                          hardware_id="cpu", values=[KeyValue(key="rtf", value="0.8")])
    diag.status = [st]
    out.append(("/sim/status", "diagnostic_msgs/msg/DiagnosticArray", diag, 1_060_000_000))
    return out


@pytest.fixture
def written_bag(tmp_path):
    """A bag written by BagWriter from :func:`sample_messages`; returns (bag_dir, samples)."""
    from rclpy.serialization import serialize_message

    from dct_mount_sim.recording.bag_writer import BagWriter

    samples = sample_messages()
    bag_dir = tmp_path / "sample_bag"
    with BagWriter(bag_dir) as bag:
        for topic, type_name, msg, t in samples:
            if topic not in bag.topics:
                qos = {"reliability": "best_effort", "depth": 1} if topic == "/clock" else {"depth": 10}
                bag.add_topic(topic, type_name, qos)
            bag.write(topic, serialize_message(msg), t)
    return bag_dir, samples


@pytest.fixture
def unindexed_mcap(tmp_path):
    """Path of a finished but unindexed MCAP file (:func:`write_unindexed_mcap`)."""
    p = tmp_path / "unindexed.mcap"
    from bag_samples import write_unindexed_mcap

    write_unindexed_mcap(p)
    return p

