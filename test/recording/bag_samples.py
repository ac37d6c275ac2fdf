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


def jerk_mcap_bytes(folder, n: int = 300, per_chunk: int = 20) -> bytes:
    """Bytes of a finished bag file with ``n`` ``/vehicle/jerk`` messages (``vector.x`` = i,
    log time i ns) in chunks of ``per_chunk`` messages (a flush after each), written to
    ``folder`` (its ``<name>.mcap``)."""
    from geometry_msgs.msg import Vector3Stamped

    from dct_mount_sim.recording.bag_writer import BagWriter

    with BagWriter(folder) as w:
        for i in range(n):
            m = Vector3Stamped()
            m.vector.x = float(i)
            w.write_message("/vehicle/jerk", m, log_time_ns=i)
            if i % per_chunk == per_chunk - 1:
                w.flush()
    return (folder / f"{folder.name}.mcap").read_bytes()

