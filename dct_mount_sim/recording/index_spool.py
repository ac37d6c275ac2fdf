"""Chunk indexes of an MCAP file being written, kept in an anonymous temporary file.

The ``mcap`` library's :class:`mcap.writer.Writer` keeps one :class:`~mcap.records.ChunkIndex`
object per chunk in a list until :meth:`~mcap.writer.Writer.finish` writes the file's summary:
about 1.5 KB of Python objects per chunk with 16 channels (measured with ``tracemalloc``). The
recorder ends a chunk at every flush (``FLUSH_PERIOD_S``, so that a killed recorder loses at most
that much), ten chunks per wall second, so the list grows by some 65 MB per hour of recording.

:class:`ChunkIndexSpool` takes the list's place: ``append`` serialises the record (the bytes that
``finish`` would write, 233 bytes with 16 channels) to a temporary file that the operating
system deletes when it is closed or when the process dies, and iteration gives the records back,
in order, as objects whose ``write`` copies those bytes into the summary. The writer uses only
``append`` and iteration on the list (``mcap`` 1.x); :func:`install` checks that the attribute
is there and is a list before replacing it, and refuses otherwise, so that a library change shows
as an error instead of as memory growth.
"""

from __future__ import annotations

import struct
import tempfile

from mcap.data_stream import RecordBuilder
from mcap.writer import Writer

_ATTR = "_Writer__chunk_indices"
_HEADER = struct.Struct("<BQ")  # opcode, record length (MCAP record framing)
_READ_BLOCK = 1 << 20


class _RawRecord:
    """One serialised MCAP record, written back verbatim by ``write(builder)``."""

    __slots__ = ("data",)

    def __init__(self, data: bytes):
        self.data = data

    def write(self, builder: RecordBuilder) -> None:
        builder.write(self.data)


class ChunkIndexSpool:
    """A list-like store of chunk index records on disk: ``append``, ``len`` and iteration."""

    def __init__(self):
        self._file = tempfile.TemporaryFile(prefix="dct_mount_sim_chunk_index_")  # noqa: SIM115
        self._count = 0
        self._bytes = 0

    def append(self, index) -> None:
        builder = RecordBuilder()
        index.write(builder)
        data = builder.end()
        self._file.write(data)
        self._count += 1
        self._bytes += len(data)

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
            while len(pending) - pos >= _HEADER.size:
                _, length = _HEADER.unpack_from(pending, pos)
                end = pos + _HEADER.size + length
                if end > len(pending):
                    break
                yield _RawRecord(pending[pos:end])
                pos = end
            pending = pending[pos:]
        self._file.seek(0, 2)
        if pending:
            raise ValueError(f"chunk index spool: {len(pending)} trailing bytes")

    def close(self) -> None:
        self._file.close()


def install(writer: Writer) -> ChunkIndexSpool:
    """Replace ``writer``'s in-memory chunk index list by a :class:`ChunkIndexSpool`.

    Call before the first message. Raises ``RuntimeError`` when the ``mcap`` writer does not
    hold its chunk indexes where this module expects them (an ``mcap`` version it does not know).
    """
    current = getattr(writer, _ATTR, None)
    if not isinstance(current, list) or current:
        raise RuntimeError(
            "mcap writer: chunk index list not found (unsupported mcap version); "
            "the recorder would hold every chunk index in memory"
        )
    spool = ChunkIndexSpool()
    setattr(writer, _ATTR, spool)
    return spool
