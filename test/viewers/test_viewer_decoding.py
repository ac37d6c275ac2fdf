"""Bags decode with the viewer stack (Foxglove / Lichtblick libraries) in Node.js.

Runs ``tools/viewer_check/check_mcap.mjs`` (``@mcap/core`` indexed reader, ``@foxglove/rosmsg``
schema parser, ``@foxglove/rosmsg2-serialization`` CDR reader) on bags written by BagWriter.
The npm packages are installed with ``npm ci`` from the committed package-lock.json.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from dct_mount_sim.recording.bag_writer import BagWriter
from dct_mount_sim.recording.topics import DEFAULT_TOPICS

TOOL = Path(__file__).resolve().parents[2] / "tools" / "viewer_check"

pytestmark = pytest.mark.skipif(
    shutil.which("node") is None or shutil.which("npm") is None,
    reason="node and npm are needed to run the viewer decoding check (tools/viewer_check)",
)


@pytest.fixture(scope="module")
def viewer_check():
    """Path of check_mcap.mjs with its node_modules installed (``npm ci`` when missing/stale)."""
    lock = TOOL / "package-lock.json"
    installed = TOOL / "node_modules" / ".package-lock.json"
    if not installed.is_file() or installed.stat().st_mtime < lock.stat().st_mtime:
        proc = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=TOOL,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"npm ci failed in {TOOL}:\n{proc.stdout}\n{proc.stderr}"
    return TOOL / "check_mcap.mjs"


def run_check(script: Path, mcap: Path) -> tuple[int, dict | None, str]:
    proc = subprocess.run(["node", str(script), str(mcap)], capture_output=True, text=True, timeout=120)
    report = json.loads(proc.stdout) if proc.stdout.strip() else None
    return proc.returncode, report, proc.stderr


def messages_for(type_name: str, k: int):
    """A non-trivial message of each default type (k varies the content)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    if type_name == "rosgraph_msgs/msg/Clock":
        m = Clock()
        m.clock.sec, m.clock.nanosec = 3, 1000 * k
    elif type_name == "geometry_msgs/msg/Vector3Stamped":
        m = Vector3Stamped()
        m.header.frame_id = "vehicle"
        m.vector.x = 0.1 * k
    elif type_name == "geometry_msgs/msg/AccelStamped":
        m = AccelStamped()
        m.header.frame_id = "vehicle"
        m.accel.linear.x, m.accel.angular.z = 1.5, -0.25 * k
    elif type_name == "geometry_msgs/msg/WrenchStamped":
        m = WrenchStamped()
        m.header.frame_id = "mnt"  # odd length: padding before the doubles
        m.wrench.force.z, m.wrench.torque.y = 900.0 + k, 12.5
    elif type_name == "sensor_msgs/msg/JointState":
        m = JointState(name=["engine", "c1"], position=[1.0, 2.0 * k], velocity=[3.0], effort=[])
    elif type_name == "diagnostic_msgs/msg/DiagnosticArray":
        m = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.OK, name="sim", message="ok",
                                                     values=[KeyValue(key="k", value=str(k))])])
    else:  # pragma: no cover - DEFAULT_TOPICS changed: extend this function
        raise AssertionError(f"no sample for {type_name}")
    return m


def test_every_default_topic_decodes_with_viewer_libraries(viewer_check, tmp_path):
    from rclpy.serialization import serialize_message

    expected = {}
    with BagWriter(tmp_path / "viewer") as bag:
        t = 1_000_000_000
        for k in range(3):
            for i, (topic, type_name) in enumerate(DEFAULT_TOPICS.items()):
                if k > 0 and i % 2:  # different counts per topic
                    continue
                if topic not in bag.topics:
                    bag.add_topic(topic, type_name, {"depth": 10})
                bag.write(topic, serialize_message(messages_for(type_name, k)), t)
                expected[topic] = expected.get(topic, 0) + 1
                t += 1_000_000
    rc, report, err = run_check(viewer_check, tmp_path / "viewer" / "viewer.mcap")
    assert rc == 0, err
    assert report["profile"] == "ros2"
    assert {topic: v["count"] for topic, v in report["topics"].items()} == expected
    assert all(v["count"] > 0 for v in report["topics"].values())
    assert {topic: v["type"] for topic, v in report["topics"].items()} == DEFAULT_TOPICS
    assert report["messages"] == sum(expected.values())


def test_schema_missing_a_dependency_is_reported(viewer_check, tmp_path):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message

    from dct_mount_sim.recording import msgdefs

    root_only = msgdefs.msg_text("geometry_msgs/msg/WrenchStamped")  # no Wrench/Header definitions
    with BagWriter(tmp_path / "broken") as bag:
        bag.add_topic("/mount/total_wrench", "geometry_msgs/msg/WrenchStamped", schema_text=root_only,
                      type_hash=msgdefs.definition("geometry_msgs/msg/WrenchStamped")[1])
        bag.write("/mount/total_wrench", serialize_message(WrenchStamped()), 1)
    rc, report, err = run_check(viewer_check, tmp_path / "broken" / "broken.mcap")
    assert rc == 1
    assert report["errors"] and "geometry_msgs/msg/WrenchStamped" in report["errors"][0]
    assert report["topics"]["/mount/total_wrench"]["count"] == 0


def test_bad_payloads_are_reported(viewer_check, tmp_path):
    from geometry_msgs.msg import Vector3, WrenchStamped
    from rclpy.serialization import serialize_message

    with BagWriter(tmp_path / "badpayload") as bag:
        bag.add_topic("/sim/status", "diagnostic_msgs/msg/DiagnosticArray")
        bag.write("/sim/status", serialize_message(Vector3(x=1e300, y=2.0, z=3.0)), 1)  # too short
        bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped")
        bag.write("/vehicle/jerk", serialize_message(WrenchStamped()), 2)  # 24 bytes too long
    rc, report, _err = run_check(viewer_check, tmp_path / "badpayload" / "badpayload.mcap")
    assert rc == 1
    assert any("/sim/status" in e for e in report["errors"])
    assert any("/vehicle/jerk" in e and "24 byte(s) left" in e for e in report["errors"])


def test_unfinished_file_is_refused_by_indexed_reader(viewer_check, tmp_path):
    from geometry_msgs.msg import Vector3Stamped

    with BagWriter(tmp_path / "cut") as bag:
        for i in range(50):
            bag.write_message("/vehicle/jerk", Vector3Stamped(), i)
    data = (tmp_path / "cut" / "cut.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rc, report, err = run_check(viewer_check, cut)
    assert rc == 2 and report is None
    assert "not a readable indexed MCAP" in err
