"""Chunk indexes spooled to a temporary file: same MCAP summary as the in-memory list, no growth."""

from __future__ import annotations

import struct

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.highlevel import AnyReader

from dct_mount_sim.recording import index_spool
from dct_mount_sim.recording.bag_writer import BagWriter


def float64_cdr(value: float) -> bytes:
    return b"\x00\x01\x00\x00" + struct.pack("<d", value)


def write_bag(folder, monkeypatch=None, n: int = 2000, flush_every: int = 7) -> BagWriter:
    if monkeypatch is not None:  # the library's own in-memory list
        monkeypatch.setattr(index_spool, "install", lambda writer: index_spool.ChunkIndexSpool())
    w = BagWriter(folder, name="b")
    w.add_topic("/a", "std_msgs/msg/Float64")
    w.add_topic("/b", "std_msgs/msg/Float64")
    for i in range(n):
        w.write("/a", float64_cdr(i), 1_000_000 * i)
        w.write("/b", float64_cdr(-i), 1_000_000 * i + 1)
        if i % flush_every == flush_every - 1:
            w.flush()
    return w


def summary(path):
    with open(path, "rb") as f:
        return make_reader(f).get_summary()


def test_spooled_summary_equals_the_in_memory_one(tmp_path, monkeypatch):
    spooled = write_bag(tmp_path / "spooled")
    held_in_writer = spooled._writer._Writer__chunk_indices
    assert isinstance(held_in_writer, index_spool.ChunkIndexSpool)
    chunks = len(held_in_writer)
    assert chunks == 2000 // 7  # a chunk per flush; the last rows are still in the open chunk
    spooled.close()
    plain = write_bag(tmp_path / "plain", monkeypatch)
    assert isinstance(plain._writer._Writer__chunk_indices, list)
    plain.close()
    a, b = summary(spooled.mcap_path), summary(plain.mcap_path)
    assert len(a.chunk_indexes) == len(b.chunk_indexes) == a.statistics.chunk_count == chunks + 1
    assert a.chunk_indexes == b.chunk_indexes
    assert a.statistics.message_count == 4000
    with AnyReader([spooled.path]) as reader:
        assert sum(1 for _ in reader.messages()) == 4000


def test_spool_keeps_no_records_in_memory(tmp_path):
    w = write_bag(tmp_path / "bag", n=700)
    spool = w._index_spool
    assert len(spool) >= 100 and spool.nbytes > 50 * len(spool)
    assert not [v for v in vars(spool).values() if isinstance(v, (list, dict))]
    records = list(spool)
    assert len(records) == len(spool) and records[0].data[0] == 0x08  # CHUNK_INDEX opcode
    w.close()


def test_install_refuses_an_unknown_writer_layout():
    class Other:
        pass

    with pytest.raises(RuntimeError, match="unsupported mcap version"):
        index_spool.install(Other())
    import io

    w = Writer(io.BytesIO())
    assert isinstance(index_spool.install(w), index_spool.ChunkIndexSpool)
