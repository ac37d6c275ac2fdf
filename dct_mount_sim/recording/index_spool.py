"""Chunk indexes of an MCAP file being written, kept in an anonymous temporary file.

``rosbags``' MCAP storage (``rosbags.rosbag2.storage_mcap.McapWriter``) keeps the body of one
chunk index record per chunk, as a ``BytesIO``, in its ``chunks`` list until ``close`` writes
the file's summary. The recorder ends a chunk at every flush (``FLUSH_PERIOD_S``, so that a
killed recorder loses at most that much), ten chunks per wall second, so the list grows with the
recording's length (``benchmarks/bench_recorder_memory.py`` measures by how much).

:class:`ChunkIndexSpool` takes the list's place: ``append`` copies the record body to a
temporary file that the operating system deletes when it is closed or when the process dies, and
iteration gives the bodies back, in order, as ``BytesIO`` objects positioned at their end (what
``close`` reads with ``tell`` and ``getbuffer``). The storage uses only ``append`` and iteration
on the list; :func:`install` checks that the attribute is there and is an empty list before
replacing it, and refuses otherwise, so that a library change shows as an error instead of as
memory growth.
"""

from __future__ import annotations

import struct
import tempfile
from io import BytesIO

_ATTR = "chunks"
_LENGTH = struct.Struct("<Q")
_READ_BLOCK = 1 << 20


class ChunkIndexSpool:
    """A list-like store of chunk index record bodies on disk: ``append``, ``len`` and iteration."""

    def __init__(self):
        self._file = tempfile.TemporaryFile(prefix="dct_mount_sim_chunk_index_")  # noqa: SIM115
        self._count = 0
        self._bytes = 0

    def append(self, record: BytesIO) -> None:
        data = bytes(record.getbuffer()[: record.tell()])
        self._file.write(_LENGTH.pack(len(data)))
        self._file.write(data)
        self._count += 1
        self._bytes += _LENGTH.size + len(data)

    def __len__(self) -> int:
        return self._count

    @property
    def nbytes(self) -> int:
        """Bytes spooled so far."""
        return self._bytes

    def __iter__(self):
        self._file.flush()
        self._file.seek(0)
        pending = b""
        while True:
            block = self._file.read(_READ_BLOCK)
            if not block:
                break
            pending += block
            pos = 0
            while len(pending) - pos >= _LENGTH.size:
                (length,) = _LENGTH.unpack_from(pending, pos)
                end = pos + _LENGTH.size + length
                if end > len(pending):
                    break
                out = BytesIO()
                out.write(pending[pos + _LENGTH.size:end])
                yield out
                pos = end
            pending = pending[pos:]
        self._file.seek(0, 2)
        if pending:
            raise ValueError(f"chunk index spool: {len(pending)} trailing bytes")

    def close(self) -> None:
        self._file.close()


def install(storage) -> ChunkIndexSpool:
    """Replace the in-memory chunk index list of a ``rosbags`` MCAP storage writer by a
    :class:`ChunkIndexSpool`.

    Call before the first message. Raises ``RuntimeError`` when the storage does not hold its
    chunk indexes where this module expects them (a ``rosbags`` version it does not know).
    """
    current = getattr(storage, _ATTR, None)
    if not isinstance(current, list) or current:
        raise RuntimeError(
            "rosbags MCAP storage: chunk index list not found (unsupported rosbags version); "
            "the recorder would hold every chunk index in memory"
        )
    spool = ChunkIndexSpool()
    setattr(storage, _ATTR, spool)
    return spool
