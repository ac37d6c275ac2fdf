"""BagWriter (``rosbags.rosbag2.Writer``, MCAP storage) round trip, checked with two independent
readers (mcap + mcap_ros2, rosbags), and what it adds: flush, refused writes, atexit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import warnings

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from dct_mount_sim.recording import msgdefs
from dct_mount_sim.recording.bag_reader import BagReader
from dct_mount_sim.recording.bag_writer import BagWriter
from dct_mount_sim.recording.errors import BagError, BagExistsError, BagWriteError, TruncatedBagWarning

QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def by_topic(samples):
    out = {}
    for topic, type_name, msg, t in samples:
        out.setdefault(topic, []).append((type_name, msg, t))
    return out


def test_layout_and_metadata_yaml(written_bag):
    bag_dir, samples = written_bag
    assert sorted(os.listdir(bag_dir)) == ["metadata.yaml", "sample_bag.mcap"]  # no temp files left
    doc = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    assert sorted(info) == sorted(["version", "storage_identifier", "duration", "starting_time", "message_count",
                                   "topics_with_message_count", "compression_format", "compression_mode",
                                   "relative_file_paths", "files", "custom_data", "ros_distro"])
    times = [t for *_, t in samples]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(samples)
    assert info["starting_time"] == {"nanoseconds_since_epoch": min(times)}
    assert info["duration"] == {"nanoseconds": max(times) - min(times)}
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["sample_bag.mcap"]
    assert info["files"] == [{"path": "sample_bag.mcap",
                              "starting_time": {"nanoseconds_since_epoch": min(times)},
                              "duration": {"nanoseconds": max(times) - min(times)},
                              "message_count": len(samples)}]
    assert info["custom_data"] is None and info["ros_distro"] == "rosbags"
    expected = {topic: (v[0][0], len(v)) for topic, v in by_topic(samples).items()}
    got = {}
    for entry in info["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        assert sorted(tm) == sorted(["name", "type", "serialization_format", "offered_qos_profiles",
                                     "type_description_hash"])
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == msgdefs.definition(tm["type"])[1]
        assert tm["type_description_hash"].startswith("RIHS01_")
        assert isinstance(tm["offered_qos_profiles"], list)  # v9: a real YAML list
        assert sorted(tm["offered_qos_profiles"][0]) == sorted(QOS_KEYS)
        got[tm["name"]] = (tm["type"], entry["message_count"])
    assert got == expected
    clock = next(e for e in info["topics_with_message_count"] if e["topic_metadata"]["name"] == "/clock")
    qos = clock["topic_metadata"]["offered_qos_profiles"][0]
    assert qos["reliability"] == "best_effort" and qos["depth"] == 1 and qos["history"] == "keep_last"
    assert qos["deadline"] == {"sec": 9223372036, "nsec": 854775807}


def test_mcap_records_with_mcap_ros2_decoder(written_bag):
    bag_dir, samples = written_bag
    path = bag_dir / "sample_bag.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(samples)
        assert summary.chunk_indexes, "chunk indexes missing"
        for ci in summary.chunk_indexes:
            assert ci.compression == ""
            assert ci.message_index_offsets, "message indexes missing"
        types = {topic: v[0][0] for topic, v in by_topic(samples).items()}
        assert {s.name for s in summary.schemas.values()} == set(types.values())
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == msgdefs.definition(schema.name)[0]
        assert {c.topic for c in summary.channels.values()} == set(types)
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert sorted(ch.metadata) == ["offered_qos_profiles"]  # rosbags: no topic_type_hash here
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert isinstance(qos, list) and sorted(qos[0]) == sorted(QOS_KEYS)
            assert summary.schemas[ch.schema_id].name == types[ch.topic]
        metas = list(reader.iter_metadata())
        assert [m.name for m in metas] == ["rosbag2"]
        embedded = yaml.safe_load(metas[0].metadata["serialized_metadata"])
        # rosbags embeds the inner mapping of metadata.yaml
        assert embedded == yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]

        decoded = list(reader.iter_decoded_messages(log_time_order=True))
    expected = sorted(samples, key=lambda s: s[3])
    assert len(decoded) == len(expected)
    for (schema, channel, message, obj), (topic, type_name, msg, t) in zip(decoded, expected, strict=True):
        assert channel.topic == topic and schema.name == type_name
        assert message.log_time == t and message.publish_time == t  # rosbags: one time per message
        if topic == "/vehicle/jerk":
            assert (obj.vector.x, obj.vector.y, obj.vector.z) == (msg.vector.x, msg.vector.y, msg.vector.z)
            assert obj.header.frame_id == "vehicle"
            assert (obj.header.stamp.sec, obj.header.stamp.nanosec) == (msg.header.stamp.sec,
                                                                        msg.header.stamp.nanosec)
        elif topic == "/driveline/joint_states":
            assert list(obj.name) == list(msg.name)
            assert list(obj.position) == list(msg.position) and list(obj.effort) == list(msg.effort)
        elif topic == "/sim/status":
            assert obj.status[0].level == b"\x01" or obj.status[0].level == 1
            assert obj.status[0].values[0].key == "rtf" and obj.status[0].values[0].value == "0.8"
        elif topic == "/clock":
            assert obj.clock.sec * 10**9 + obj.clock.nanosec == t
        elif topic == "/mount/left/wrench":
            assert obj.wrench.force.z == msg.wrench.force.z and obj.wrench.torque.x == msg.wrench.torque.x


def test_rosbags_reader_on_directory(written_bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag_dir, samples = written_bag
    store = get_typestore(Stores.ROS2_JAZZY)
    times = [t for *_, t in samples]
    with Reader(bag_dir) as reader:
        assert reader.message_count == len(samples)
        assert reader.start_time == min(times)
        assert reader.duration == max(times) - min(times) + 1  # rosbags counts the end inclusively
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {topic: len(v) for topic, v in by_topic(samples).items()}
        for c in reader.connections:
            assert c.digest == msgdefs.definition(c.msgtype)[1] == store.hash_rihs01(c.msgtype)
            assert c.ext.serialization_format == "cdr"
            assert len(c.ext.offered_qos_profiles) == 1
        got = []
        for conn, t, raw in reader.messages():
            got.append((conn.topic, t, store.deserialize_cdr(raw, conn.msgtype)))
    expected = sorted(samples, key=lambda s: s[3])
    assert [(g[0], g[1]) for g in got] == [(s[0], s[3]) for s in expected]
    for (topic, _t, obj), (_, _, msg, _) in zip(got, expected, strict=True):
        if topic == "/mount/left/wrench":
            assert obj.wrench.force.z == msg.wrench.force.z
            assert obj.header.frame_id == "mount_left"
        elif topic == "/driveline/joint_states":
            assert list(obj.name) == ["engine", "clutch1", "clutch2"]
            assert obj.velocity.tolist() == list(msg.velocity)
        elif topic == "/vehicle/accel":
            assert obj.accel.linear.x == 2.75


def test_rosbags_reads_the_schema_text_of_a_bare_mcap(written_bag):
    """rosbags parses our ros2msg schemas itself (bare file, no metadata.yaml help)."""
    from rosbags.typesys import get_types_from_msg

    bag_dir, _ = written_bag
    with BagReader(bag_dir / "sample_bag.mcap") as bag:
        for info in bag.topics.values():
            types = get_types_from_msg(info.schema_text, info.type_name)
            assert info.type_name in types


def test_our_reader_values_and_order(written_bag):
    bag_dir, samples = written_bag
    with BagReader(bag_dir) as bag:
        assert not bag.truncated
        assert bag.message_count == len(samples)
        assert bag.metadata["version"] == 9
        msgs = list(bag.messages())
        raw = list(bag.messages(raw=True, topics=["/vehicle/jerk"]))
        window = list(bag.messages(start_ns=1_010_000_000, end_ns=1_020_000_000))
    expected = sorted(samples, key=lambda s: s[3])
    assert [(m.topic, m.log_time_ns) for m in msgs] == [(s[0], s[3]) for s in expected]
    # rclpy messages compare by value
    assert all(m.message == s[2] for m, s in zip(msgs, expected, strict=True))
    assert all(m.message is None for m in raw) and len(raw) == 5
    assert {m.log_time_ns for m in window} == {1_010_000_000 + k for k in range(4)}


def test_chunks_end_at_a_flush_or_past_1_mib_and_are_indexed(tmp_path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    js = JointState()
    js.position = [float(i) for i in range(2000)]  # ~16 KB per message
    data = serialize_message(js)
    n = 200  # ~3.2 MB: rosbags ends a chunk once it exceeds 1 MiB
    with BagWriter(tmp_path / "big") as bag:
        bag.add_topic("/driveline/joint_states", "sensor_msgs/msg/JointState")
        for i in range(n):
            bag.write("/driveline/joint_states", data, i * 1000)
            if i in (9, 10):
                bag.flush()  # a chunk of 10 messages, one of 1, then full ones
        bag.flush()
        bag.flush()  # nothing open: no empty chunk
    with open(tmp_path / "big" / "big.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    sizes = [ci.uncompressed_size for ci in summary.chunk_indexes]
    assert len(sizes) >= 4 and all(s > 0 for s in sizes)
    record = len(data) + 31  # message record: opcode, length, channel, sequence, two times
    assert 10 * record <= sizes[0] <= 10 * record + 2048 and sizes[1] == record  # first: schema, channel
    for size in sizes[2:-1]:
        assert 2**20 < size <= 2**20 + record
    with BagReader(tmp_path / "big") as bag:
        assert [m.log_time_ns for m in bag.messages(raw=True)] == [i * 1000 for i in range(n)]


def test_refuses_non_empty_dir_accepts_empty_dir(tmp_path):
    full = tmp_path / "full"
    full.mkdir()
    (full / "x.txt").write_text("x")
    with pytest.raises(BagExistsError) as exc:
        BagWriter(full)
    assert "not empty" in str(exc.value) and str(full) in str(exc.value) and "\n" not in str(exc.value)
    assert sorted(os.listdir(full)) == ["x.txt"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with BagWriter(empty) as bag:
        assert bag.mcap_path == empty / "empty.mcap"
    assert sorted(os.listdir(empty)) == ["empty.mcap", "metadata.yaml"]
    afile = tmp_path / "afile"
    afile.write_text("")
    with pytest.raises(BagExistsError):
        BagWriter(afile)


def test_api_errors_and_idempotent_close(tmp_path):
    bag = BagWriter(tmp_path / "b", close_at_exit=False)
    bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped")
    first = bag.topics["/vehicle/jerk"]
    assert bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped") is first  # same again: no-op
    with pytest.raises(BagError, match="already added with type"):
        bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/AccelStamped")
    with pytest.raises(BagError, match="not a fully qualified name"):
        bag.add_topic("vehicle/jerk", "geometry_msgs/msg/Vector3Stamped")
    with pytest.raises(BagError, match="NoSuchType"):
        bag.add_topic("/x", "geometry_msgs/msg/NoSuchType")
    with pytest.raises(BagError, match="unknown key"):
        bag.add_topic("/y", "geometry_msgs/msg/Vector3Stamped", {"reliabilty": "reliable"})
    with pytest.raises(BagError, match="was not added"):
        bag.write("/nope", b"\x00\x01\x00\x00", 0)
    with pytest.raises(BagError, match="not serialised bytes"):
        bag.write("/vehicle/jerk", "text", 0)
    with pytest.raises(BagError, match="negative time"):
        bag.write("/vehicle/jerk", b"\x00\x01\x00\x00", -1)
    bag.close()
    bag.close()  # idempotent
    assert bag.closed
    with pytest.raises(BagError, match="closed"):
        bag.write("/vehicle/jerk", b"\x00\x01\x00\x00", 0)
    with BagReader(tmp_path / "b") as r:
        assert r.message_count == 0 and list(r.topics) == ["/vehicle/jerk"]


def test_exception_inside_with_block_still_finishes_the_file(tmp_path):
    from geometry_msgs.msg import Vector3Stamped

    with pytest.raises(RuntimeError, match="boom"):
        with BagWriter(tmp_path / "b") as bag:
            bag.write_message("/vehicle/jerk", Vector3Stamped(), 5)
            raise RuntimeError("boom")
    with BagReader(tmp_path / "b") as r:
        assert not r.truncated and r.message_count == 1
        assert r.topics["/vehicle/jerk"].type_name == "geometry_msgs/msg/Vector3Stamped"


WRITER_SCRIPT = textwrap.dedent(
    """
    import os, sys, signal, time
    from geometry_msgs.msg import Vector3Stamped
    from dct_mount_sim.recording.bag_writer import BagWriter
    bag = BagWriter(sys.argv[1])
    for i in range(200):
        m = Vector3Stamped(); m.vector.x = float(i)
        bag.write_message("/vehicle/jerk", m, i)
        if i % 20 == 19 and i < 150:
            bag.flush()                  # what the recorder does every 0.1 s
    mode = sys.argv[2]
    if mode == "exit":
        sys.exit(3)                      # no close(): atexit must finish the file
    if mode == "raise":
        raise RuntimeError("uncaught")   # atexit runs after the traceback
    if mode == "kill":
        os.kill(os.getpid(), signal.SIGKILL)  # the flushed chunks are in the file, the open one is not
    """
)


@pytest.mark.parametrize("mode,rc", [("exit", 3), ("raise", 1)])
def test_atexit_finishes_file_on_exit_and_uncaught_exception(tmp_path, mode, rc):
    bag_dir = tmp_path / "b"
    proc = subprocess.run([sys.executable, "-c", WRITER_SCRIPT, str(bag_dir), mode],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == rc, proc.stderr
    with BagReader(bag_dir) as r:
        assert not r.truncated
        assert r.message_count == 200
        assert r.metadata["message_count"] == 200


def test_killed_writer_leaves_truncated_file_that_reads_with_warning(tmp_path):
    bag_dir = tmp_path / "b"
    proc = subprocess.run([sys.executable, "-c", WRITER_SCRIPT, str(bag_dir), "kill"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not (bag_dir / "metadata.yaml").exists()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with BagReader(bag_dir) as r:
            assert r.truncated
            xs = [m.message.vector.x for m in r.messages()]
    assert any(issubclass(w.category, TruncatedBagWarning) for w in caught)
    assert xs == [float(i) for i in range(140)]  # every flushed message, not the open chunk


def test_refused_write_is_one_line_and_closes_quietly(tmp_path):
    """A file-size limit (as a full disk) refuses the write that ends a chunk: one line naming
    the disk, nothing more is written, close() does not raise and writes no metadata.yaml."""
    script = textwrap.dedent(
        """
        import resource, sys
        from geometry_msgs.msg import Vector3Stamped
        from dct_mount_sim.recording.bag_writer import BagWriter
        from dct_mount_sim.recording.errors import BagWriteError
        resource.setrlimit(resource.RLIMIT_FSIZE, (40_000, 40_000))
        bag = BagWriter(sys.argv[1])
        written = 0
        try:
            for i in range(100_000):
                m = Vector3Stamped(); m.vector.x = float(i)
                bag.write_message("/vehicle/jerk", m, i)
                written += 1
                if i % 20 == 19:
                    bag.flush()
        except BagWriteError as exc:
            print(written, exc, sep="\\n")
        bag.close()
        bag.close()
        try:
            bag.write("/vehicle/jerk", b"\\x00\\x01\\x00\\x00", 0)
        except Exception as exc:
            print(type(exc).__name__)
        """
    )
    bag_dir = tmp_path / "b"
    proc = subprocess.run([sys.executable, "-c", script, str(bag_dir)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    written, line, after = proc.stdout.splitlines()
    assert "writing failed on the disk mounted at" in line and "File too large" in line and str(bag_dir) in line
    assert after == "BagError"
    assert not (bag_dir / "metadata.yaml").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TruncatedBagWarning)
        with BagReader(bag_dir) as r:
            xs = [m.message.vector.x for m in r.messages()]
    assert xs == [float(i) for i in range(len(xs))] and 0 < len(xs) <= int(written)
    assert issubclass(BagWriteError, BagError)


def test_a_rosbags_storage_without_close_chunk_is_refused_at_open(tmp_path, monkeypatch):
    """The flush (crash bound) ends chunks through the MCAP storage's close_chunk: without it the
    writer refuses to start, in one line, and leaves no file behind open."""
    from rosbags.rosbag2 import storage_mcap

    monkeypatch.delattr(storage_mcap.McapWriter, "close_chunk")
    with pytest.raises(BagError, match="unsupported rosbags version") as exc:
        BagWriter(tmp_path / "b", close_at_exit=False)
    assert "\n" not in str(exc.value)


def test_disk_refusing_the_summary_is_recorded_not_raised(tmp_path):
    """Nothing flushed, so the first write to the file is at close(): it is refused, close() records
    the one line in write_error and returns; the file is left for ``bag reindex``."""
    script = textwrap.dedent(
        """
        import resource, sys
        from geometry_msgs.msg import Vector3Stamped
        from dct_mount_sim.recording.bag_writer import BagWriter
        bag = BagWriter(sys.argv[1])
        for i in range(5000):
            m = Vector3Stamped(); m.vector.x = float(i)
            bag.write_message("/vehicle/jerk", m, i)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
        bag.close()
        print(bag.write_error)
        """
    )
    bag_dir = tmp_path / "b"
    proc = subprocess.run([sys.executable, "-c", script, str(bag_dir)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert "writing failed on the disk mounted at" in proc.stdout and "after 5000 message(s)" in proc.stdout
    assert not (bag_dir / "metadata.yaml").exists()
    assert (bag_dir / "b.mcap").stat().st_size <= 20_000
