"""Message definitions and type hashes from rosbags' type store, checked against what rosidl installs."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from dct_mount_sim.recording import msgdefs
from dct_mount_sim.recording.topics import DEFAULT_TOPICS

SEP = "\n" + "=" * 80 + "\nMSG: "


def split_schema(text: str) -> tuple[str, list[tuple[str, str]]]:
    """Root text and [(pkg/Type, text), ...] of a ros2msg schema."""
    parts = text.split(SEP)
    deps = []
    for part in parts[1:]:
        name, _, body = part.partition("\n")
        deps.append((name, body))
    return parts[0], deps


@pytest.mark.parametrize("type_name", sorted(set(DEFAULT_TOPICS.values())))
def test_hash_of_every_recorded_type_equals_rosidls(type_name):
    """rosbags computes the RIHS01 hash; rosidl installs its own next to the .msg file."""
    t = msgdefs.parse_type_name(type_name)
    doc = json.loads((Path(sys.prefix) / "share" / t.package / "msg" / f"{t.name}.json").read_text())
    installed = next(e["hash_string"] for e in doc["type_hashes"] if e["type_name"] == t.full)
    text, digest = msgdefs.definition(type_name)
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", digest) and digest == installed
    assert msgdefs.hash_of_definition(type_name, text) == installed  # from the schema text alone


def test_definition_is_root_then_each_dependency_once():
    root, deps = split_schema(msgdefs.definition("geometry_msgs/msg/WrenchStamped")[0])
    assert root.splitlines() == ["std_msgs/Header header", "geometry_msgs/Wrench wrench"]
    names = [n for n, _ in deps]
    assert sorted(names) == sorted(set(names)) == sorted(["geometry_msgs/Wrench", "geometry_msgs/Vector3",
                                                          "std_msgs/Header", "builtin_interfaces/Time"])
    assert "=" * 80 not in msgdefs.definition("builtin_interfaces/msg/Time")[0]


def test_schema_for():
    name, enc, data = msgdefs.schema_for("sensor_msgs/msg/JointState")
    assert (name, enc) == ("sensor_msgs/msg/JointState", "ros2msg")
    assert data.decode() == msgdefs.definition(name)[0]
    assert "float64[] position" in data.decode()


def test_type_of_an_uninstalled_store_is_registered_from_its_msg_files(tmp_path, monkeypatch):
    """A package rosbags does not know: its .msg files (found through AMENT_PREFIX_PATH) are read,
    with the types they use, and the store gives the definition and the hash."""
    msg = tmp_path / "share" / "demo_msgs" / "msg"
    msg.mkdir(parents=True)
    (msg / "Pair.msg").write_text("# two readings\nstd_msgs/Header header\nReading[2] readings\n")
    (msg / "Reading.msg").write_text("uint8 OK=0\nfloat64 value\nuint8 status\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    text, digest = msgdefs.definition("demo_msgs/msg/Pair")
    root, deps = split_schema(text)
    assert "demo_msgs/Reading[2] readings" in root
    assert {n for n, _ in deps} >= {"demo_msgs/Reading", "std_msgs/Header"}
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", digest)
    assert digest == msgdefs.hash_of_definition("demo_msgs/msg/Pair", text)
    assert digest != msgdefs.definition("demo_msgs/msg/Reading")[1]


@pytest.mark.parametrize("bad", ["", "Vector3", "geometry_msgs/msg/", "1pkg/msg/X", "a/b/c/d"])
def test_bad_type_name_is_one_line_error(bad):
    with pytest.raises(msgdefs.MessageDefinitionError) as exc:
        msgdefs.definition(bad)
    assert "\n" not in str(exc.value)
    assert repr(bad) in str(exc.value)


def test_missing_type_is_one_line_error():
    with pytest.raises(msgdefs.MessageDefinitionError) as exc:
        msgdefs.definition("geometry_msgs/msg/NoSuchType")
    assert "NoSuchType" in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(msgdefs.MessageDefinitionError, match="incomplete"):
        msgdefs.hash_of_definition("demo_msgs/msg/Lone", "demo_msgs/Missing m\n")


def test_get_message_class():
    from sensor_msgs.msg import JointState

    assert msgdefs.get_message_class("sensor_msgs/msg/JointState") is JointState
    with pytest.raises(msgdefs.MessageDefinitionError):
        msgdefs.get_message_class("no_such_pkg/msg/X")
