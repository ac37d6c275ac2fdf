"""BagReader: bare files, other writers, split bags, truncated / garbage / unindexed files."""

from __future__ import annotations

import shutil
import warnings

import pytest
import yaml
from bag_samples import jerk_mcap_bytes
from mcap.writer import CompressionType, Writer

from dct_mount_sim.recording import msgdefs
from dct_mount_sim.recording.bag_reader import BagReader, bag_info
from dct_mount_sim.recording.bag_writer import BagWriter
from dct_mount_sim.recording.errors import BagError, TruncatedBagWarning


def one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text, text
    return text


def test_bare_mcap_and_folder_without_metadata_yaml(written_bag):
    bag_dir, samples = written_bag
    with BagReader(bag_dir / "sample_bag.mcap") as bare:
        assert bare.message_count == len(samples)
        assert bare.metadata is not None and bare.metadata["version"] == 9  # from the rosbag2 record
        bare_msgs = [(m.topic, m.log_time_ns, m.data) for m in bare.messages(raw=True)]
    (bag_dir / "metadata.yaml").unlink()
    with BagReader(bag_dir) as folder:
        assert [(m.topic, m.log_time_ns, m.data) for m in folder.messages(raw=True)] == bare_msgs
    info = bag_info(bag_dir)
    assert info["message_count"] == len(samples) and info["topics"]["/clock"]["count"] == 5
    assert info["duration_ns"] == max(s[3] for s in samples) - min(s[3] for s in samples)


def test_reads_a_bag_written_by_rosbags(tmp_path):
    """Any rosbag2 MCAP: here one written by the independent rosbags writer."""
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RbWriter
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    path = tmp_path / "rb"
    with RbWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/v", "geometry_msgs/msg/Vector3", typestore=store)
        for i in range(3):
            w.write(conn, 100 + i, store.serialize_cdr(Vector3(x=float(i), y=0.0, z=1.0), conn.msgtype))
    with BagReader(path) as bag:
        assert bag.topics["/v"].message_count == 3
        assert bag.topics["/v"].type_name == "geometry_msgs/msg/Vector3"
        assert [(m.log_time_ns, m.message.x) for m in bag.messages()] == [(100, 0.0), (101, 1.0), (102, 2.0)]


def test_split_bag_is_merged_in_log_time_order(tmp_path):
    from geometry_msgs.msg import Vector3Stamped

    parts = []
    for k in range(2):
        d = tmp_path / f"part{k}" / "split"
        with BagWriter(d) as w:
            for i in range(5):
                m = Vector3Stamped()
                m.vector.x = float(2 * i + k)
                w.write_message("/vehicle/jerk", m, log_time_ns=10 * (2 * i + k))
        parts.append(d)
    bag = tmp_path / "split"
    bag.mkdir()
    shutil.copy(parts[0] / "split.mcap", bag / "split.mcap")
    shutil.copy(parts[1] / "split.mcap", bag / "split_1.mcap")
    meta = yaml.safe_load((parts[0] / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"] = ["split.mcap", "split_1.mcap"]
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    with BagReader(bag) as r:
        assert len(r.files) == 2
        assert r.topics["/vehicle/jerk"].message_count == 10
        assert [m.message.vector.x for m in r.messages()] == [float(i) for i in range(10)]
        assert (r.start_time_ns, r.end_time_ns) == (0, 90)


def test_truncated_file_reads_complete_chunks_with_warning(tmp_path):
    data = jerk_mcap_bytes(tmp_path / "b")
    cut = tmp_path / "cut.mcap"
    for fraction in (0.3, 0.61, 0.97):
        cut.write_bytes(data[: int(len(data) * fraction)])
        with pytest.warns(TruncatedBagWarning, match="cut.mcap"):
            r = BagReader(cut)
        with r:
            assert r.truncated
            xs = [m.message.vector.x for m in r.messages()]
            # a cut in the data section loses the chunks after it; a cut in the summary loses none
            assert 0 < len(xs) < 300 if fraction < 0.9 else len(xs) == 300
            assert xs == [float(i) for i in range(len(xs))]
            assert r.topics["/vehicle/jerk"].message_count == len(xs)


def test_file_cut_inside_the_header_reads_nothing_with_warning(tmp_path):
    cut = tmp_path / "tiny.mcap"
    cut.write_bytes(b"\x89MCAP0\r\n\x01\x10")
    with pytest.warns(TruncatedBagWarning):
        with BagReader(cut) as r:
            assert r.message_count == 0 and list(r.messages()) == []


@pytest.mark.parametrize("content", [b"", b"hello world, not an mcap file at all" * 10, b"\x89MCAP1\r\nxxxx"])
def test_non_mcap_file_is_one_line_bag_error(tmp_path, content):
    p = tmp_path / "garbage.mcap"
    p.write_bytes(content)
    with pytest.raises(BagError) as exc:
        BagReader(p)
    assert "not an MCAP file" in one_line(exc.value) and "garbage.mcap" in str(exc.value)


def test_unindexed_mcap_is_one_line_bag_error(unindexed_mcap):
    with pytest.raises(BagError) as exc:
        BagReader(unindexed_mcap)
    assert "unindexed" in one_line(exc.value)


def test_path_and_metadata_errors(tmp_path):
    with pytest.raises(BagError, match="no such file or folder"):
        BagReader(tmp_path / "missing")
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(BagError, match="no .mcap file"):
        BagReader(tmp_path / "emptydir")
    sq = tmp_path / "sqlite_bag"
    sq.mkdir()
    (sq / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [x.db3]\n"
    )
    with pytest.raises(BagError) as exc:
        BagReader(sq)
    assert "sqlite3" in one_line(exc.value)
    bad = tmp_path / "bad_yaml"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(BagError) as exc:
        BagReader(bad)
    assert "metadata.yaml" in one_line(exc.value)
    gone = tmp_path / "gone"
    gone.mkdir()
    (gone / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        "  relative_file_paths: [gone.mcap]\n"
    )
    with pytest.raises(BagError, match="missing"):
        BagReader(gone)


def test_unknown_topic_selection(written_bag):
    bag_dir, _ = written_bag
    with BagReader(bag_dir) as r:
        with pytest.raises(BagError) as exc:
            list(r.messages(topics=["/vehicle/jerk", "/nope"]))
        assert "/nope" in one_line(exc.value) and "/vehicle/jerk" in str(exc.value)


def test_undecodable_payload_is_bag_error(tmp_path):
    d = tmp_path / "b"
    with BagWriter(d) as w:
        w.add_topic("/s", "diagnostic_msgs/msg/DiagnosticArray")
        w.write("/s", b"\x00\x01\x00\x00\xff\xff", 1)  # string length runs past the end
    with BagReader(d) as r:
        assert len(list(r.messages(raw=True))) == 1
        with pytest.raises(BagError) as exc:
            list(r.messages())
        assert "cannot deserialise" in one_line(exc.value)


def test_no_warning_for_complete_file(written_bag):
    bag_dir, _ = written_bag
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedBagWarning)
        with BagReader(bag_dir) as r:
            assert not r.truncated


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4])
def test_compressed_chunks_are_read(tmp_path, compression):
    from geometry_msgs.msg import Vector3
    from rclpy.serialization import serialize_message

    p = tmp_path / "compressed.mcap"
    with open(p, "wb") as f:
        w = Writer(f, compression=compression, chunk_size=256)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("geometry_msgs/msg/Vector3", "ros2msg",
                                msgdefs.schema_for("geometry_msgs/msg/Vector3")[2])
        cid = w.register_channel("/v", "cdr", sid)
        for i in range(40):
            w.add_message(cid, log_time=i, data=serialize_message(Vector3(x=float(i))), publish_time=i)
        w.finish()
    with BagReader(p) as r:
        assert [m.message.x for m in r.messages()] == [float(i) for i in range(40)]
