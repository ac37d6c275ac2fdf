"""Complete message definitions and type hashes (rosbag2's ros2msg schema layout)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from dct_mount_sim.recording import msgdefs

SEP = "\n" + "=" * 80 + "\nMSG: "


def split_schema(text: str) -> tuple[str, list[tuple[str, str]]]:
    """Root text and [(pkg/Type, text), ...] of a ros2msg schema."""
    parts = text.split(SEP)
    deps = []
    for part in parts[1:]:
        name, _, body = part.partition("\n")
        deps.append((name, body))
    return parts[0], deps


def share_msg(pkg: str, name: str) -> str:
    return (Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.msg").read_text()


def test_accel_stamped_definition_is_root_then_each_dependency_once():
    text = msgdefs.full_text("geometry_msgs/msg/AccelStamped")
    root, deps = split_schema(text)
    assert root == share_msg("geometry_msgs", "AccelStamped")
    names = [n for n, _ in deps]
    # Depth first, dependencies of one file in sorted order (rosbag2's std::set), each once.
    assert names == ["geometry_msgs/Accel", "geometry_msgs/Vector3", "std_msgs/Header",
                     "builtin_interfaces/Time"]
    for name, body in deps:
        pkg, typ = name.split("/")
        assert body == share_msg(pkg, typ)


def test_dependency_shared_by_two_fields_appears_once():
    text = msgdefs.full_text("geometry_msgs/msg/WrenchStamped")
    _, deps = split_schema(text)
    names = [n for n, _ in deps]
    assert names.count("geometry_msgs/Vector3") == 1
    assert set(names) == {"geometry_msgs/Wrench", "geometry_msgs/Vector3", "std_msgs/Header",
                          "builtin_interfaces/Time"}


def test_array_fields_and_constants_are_followed():
    _, deps = split_schema(msgdefs.full_text("diagnostic_msgs/msg/DiagnosticArray"))
    names = [n for n, _ in deps]
    assert names == ["diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue", "std_msgs/Header",
                     "builtin_interfaces/Time"]


def test_clock_has_builtin_time_dependency():
    root, deps = split_schema(msgdefs.full_text("rosgraph_msgs/msg/Clock"))
    assert "builtin_interfaces/Time clock" in root
    assert [n for n, _ in deps] == ["builtin_interfaces/Time"]


def test_primitive_only_message_has_no_separator():
    assert "=" * 80 not in msgdefs.full_text("builtin_interfaces/msg/Time")


def test_msg_dependencies_parser():
    text = "# comment Foo bar\nuint8 A=1\nfloat64[] x\nstd_msgs/Header header\nVector3[3] v\nstring<=5 s\n"
    assert msgdefs.msg_dependencies(text, "geometry_msgs") == ["geometry_msgs/Vector3", "std_msgs/Header"]


def test_type_hash_comes_from_installed_type_description():
    h = msgdefs.type_hash("geometry_msgs/msg/Vector3Stamped")
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", h)
    doc = json.loads((Path(sys.prefix) / "share/geometry_msgs/msg/Vector3Stamped.json").read_text())
    assert h == doc["type_hashes"][0]["hash_string"]
    assert h != msgdefs.type_hash("geometry_msgs/msg/Vector3")


def test_schema_for():
    name, enc, data = msgdefs.schema_for("sensor_msgs/msg/JointState")
    assert (name, enc) == ("sensor_msgs/msg/JointState", "ros2msg")
    assert data.decode().startswith(share_msg("sensor_msgs", "JointState"))


@pytest.mark.parametrize("bad", ["", "Vector3", "geometry_msgs/msg/", "1pkg/msg/X", "a/b/c/d"])
def test_bad_type_name_is_one_line_error(bad):
    with pytest.raises(msgdefs.MessageDefinitionError) as exc:
        msgdefs.full_text(bad)
    assert "\n" not in str(exc.value)
    assert repr(bad) in str(exc.value)


def test_missing_type_is_one_line_error():
    with pytest.raises(msgdefs.MessageDefinitionError) as exc:
        msgdefs.full_text("geometry_msgs/msg/NoSuchType")
    assert "NoSuchType" in str(exc.value) and "\n" not in str(exc.value)
    assert msgdefs.type_hash("geometry_msgs/msg/NoSuchType") == ""


def test_get_message_class():
    from sensor_msgs.msg import JointState

    assert msgdefs.get_message_class("sensor_msgs/msg/JointState") is JointState
    with pytest.raises(msgdefs.MessageDefinitionError):
        msgdefs.get_message_class("no_such_pkg/msg/X")
