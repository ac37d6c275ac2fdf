"""Sample bag files of the recording tests (importable helpers; fixtures are in conftest.py)."""

from __future__ import annotations


def write_unindexed_mcap(path) -> None:
    """Write a finished MCAP file without chunks or indexes (one Vector3 message on ``/v``)."""
    from mcap.writer import CompressionType, IndexType, Writer

    from dct_mount_sim.recording import msgdefs

    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE, use_chunking=False, index_types=IndexType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("geometry_msgs/msg/Vector3", "ros2msg",
                                msgdefs.schema_for("geometry_msgs/msg/Vector3")[2])
        cid = w.register_channel("/v", "cdr", sid)
        w.add_message(cid, log_time=1, data=b"\x00\x01\x00\x00" + bytes(24), publish_time=1)
        w.finish()


def rewrite_with_chunk_crcs(path, chunk_size: int = 2048) -> None:
    """Rewrite an MCAP file with the ``mcap`` library's writer, which stores a CRC per chunk as
    ``ros2 bag record`` does (``rosbags`` writes 0, "not computed"): same records and messages."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(m.channel_id, m.log_time, m.publish_time, m.sequence, m.data)
                    for _s, _c, m in reader.iter_messages(log_time_order=False)]
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size)
        w.start(profile="ros2", library="test")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channel_ids = {cid: w.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id], c.metadata)
                       for cid, c in summary.channels.items()}
        for cid, log_time, publish_time, sequence, data in messages:
            w.add_message(channel_ids[cid], log_time, data, publish_time, sequence)
        for name, meta in metadata:
            w.add_metadata(name, meta)
        w.finish()


def jerk_mcap_bytes(folder, n: int = 300, per_chunk: int = 20, chunk_crcs: bool = False) -> bytes:
    """Bytes of a finished bag file with ``n`` ``/vehicle/jerk`` messages (``vector.x`` = i,
    log time i ns) in chunks of ``per_chunk`` messages (a flush after each), written to
    ``folder`` (its ``<name>.mcap``); ``chunk_crcs``: rewritten with a CRC per chunk of 2 KiB
    (:func:`rewrite_with_chunk_crcs`)."""
    from geometry_msgs.msg import Vector3Stamped

    from dct_mount_sim.recording.bag_writer import BagWriter

    with BagWriter(folder) as w:
        for i in range(n):
            m = Vector3Stamped()
            m.vector.x = float(i)
            w.write_message("/vehicle/jerk", m, log_time_ns=i)
            if i % per_chunk == per_chunk - 1:
                w.flush()
    path = folder / f"{folder.name}.mcap"
    if chunk_crcs:
        rewrite_with_chunk_crcs(path)
    return path.read_bytes()

