"""Fast CDR (XCDR1, little endian) encoding of the few fixed-layout messages on the hot path.

rclpy converts every message between Python objects and C structs on publish and take (about
20 us each); the lockstep publishes about twenty messages per tick, so the port and
human-facing topics are written and read as serialised bytes instead (``publish(bytes)``,
``take_message(..., raw=True)``). The bytes are standard CDR of the standard types
(``sensor_msgs/JointState``, ``geometry_msgs/*Stamped``, ``nav_msgs/Odometry``,
``rosgraph_msgs/Clock``), byte-identical to what ``rclpy.serialization.serialize_message``
produces (checked by ``test/ros/test_cdr.py``), so any ROS subscriber reads them normally.

Layout rules used (OMG CDR, as Fast DDS writes it): a 4-byte encapsulation header
``00 01 00 00`` (CDR_LE), then fields in order, each aligned to its size relative to the end
of the header; strings are ``uint32 length incl. NUL`` + bytes + NUL; sequences are
``uint32 count`` + elements; fixed arrays have no count.
"""

from __future__ import annotations

import struct

import numpy as np

from ..constants import NS

HEADER = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


class _Writer:
    def __init__(self):
        self.buf = bytearray(HEADER)

    def align(self, n: int) -> None:
        self.buf += b"\x00" * ((-(len(self.buf) - 4)) % n)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += _U32.pack(v)

    def string(self, s: str) -> None:
        data = s.encode() + b"\x00"
        self.u32(len(data))
        self.buf += data

    def doubles(self, n: int) -> int:
        """Reserve ``n`` float64 (8-aligned); returns their byte offset."""
        self.align(8)
        off = len(self.buf)
        self.buf += b"\x00" * (8 * n)
        return off


class JointStateCodec:
    """Encoder of ``sensor_msgs/JointState`` with fixed names and array lengths.

    Parameters
    ----------
    names : sequence of str
        ``name`` entries.
    sizes : (int, int, int)
        Lengths of ``position``, ``velocity``, ``effort``.
    frame_id : str
        ``header.frame_id``.
    """

    def __init__(self, names=(), sizes=(0, 0, 0), frame_id: str = ""):
        w = _Writer()
        w.u32(0)
        w.u32(0)  # stamp
        w.string(frame_id)
        w.u32(len(names))
        for n in names:
            w.string(n)
        self.offsets = []
        for size in sizes:
            w.u32(size)
            self.offsets.append((w.doubles(size) if size else len(w.buf), size))
        self._template = bytes(w.buf)

    def decode_fast(self, data: bytes, which: int):
        """``(stamp ns, array)`` of ``data`` if it has exactly this codec's layout, else None.

        ``which`` = 0, 1, 2 for position, velocity, effort. A message from another writer
        (other names, frame id or array lengths) returns None: use :func:`decode_joint_state`.
        """
        t = self._template
        off, size = self.offsets[which]
        if len(data) != len(t) or data[12:off] != t[12:off]:
            return None
        sec, nsec = _STAMP.unpack_from(data, 4)
        return sec * NS + nsec, np.frombuffer(data, dtype="<f8", count=size, offset=off).astype(np.float64)

    def encode(self, ns: int, *arrays) -> bytes:
        """Bytes of the message stamped ``ns`` (int nanoseconds) with float64 ``arrays``
        for position, velocity, effort (omit trailing empty ones)."""
        buf = bytearray(self._template)
        _STAMP.pack_into(buf, 4, *divmod(int(ns), NS))
        for (off, size), arr in zip(self.offsets, arrays, strict=False):
            if size:
                buf[off:off + 8 * size] = np.ascontiguousarray(arr, dtype="<f8").tobytes()
        return bytes(buf)


class PortCodec(JointStateCodec):
    """The codec of one port topic as the node set writes it: ``names`` and one float64 vector of
    ``size`` values in ``field`` (``"position"``, else ``effort``), the other arrays empty."""

    def __init__(self, names, field: str, size: int):
        self.which = 0 if field == "position" else 2
        super().__init__(names, (size, 0, 0) if self.which == 0 else (0, 0, size))

    def encode_vector(self, ns: int, vec) -> bytes:
        """Bytes of the message stamped ``ns`` carrying ``vec``."""
        return self.encode(ns, vec) if self.which == 0 else self.encode(ns, (), (), vec)

    def decode_vector(self, data: bytes):
        """``(stamp ns, vector)`` of ``data`` if it has exactly this layout, else None
        (:meth:`JointStateCodec.decode_fast`)."""
        return self.decode_fast(data, self.which)

    def decode_port(self, data: bytes):
        """``(stamp ns, vector, frame_id set)`` of any JointState on this port: this layout by
        :meth:`decode_vector` (its frame id is empty), anything else by :func:`decode_joint_state`
        (the vector from ``field``). Malformed bytes raise one of :data:`MALFORMED`."""
        quick = self.decode_fast(data, self.which)
        if quick is not None:
            return quick[0], quick[1], False
        decoded = decode_joint_state(data)
        return decoded[0], decoded[2 if self.which == 0 else 4], bool(decode_frame_id(data))


MALFORMED = (ValueError, IndexError, UnicodeDecodeError)
"""What decoding malformed CDR bytes raises."""


def decode_stamp(data: bytes) -> int:
    """``header.stamp`` in nanoseconds of any message that starts with a Header (or a Clock)."""
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * NS + nsec


def decode_frame_id(data: bytes) -> str:
    """``header.frame_id`` of a serialised Header-first message."""
    (n,) = _U32.unpack_from(data, 12)
    return data[16:15 + n].decode()


def decode_joint_state(data: bytes):
    """``(stamp ns, names, position, velocity, effort)`` of a serialised JointState.

    The arrays are float64 numpy copies (the exact bits sent).
    """
    sec, nsec = _STAMP.unpack_from(data, 4)
    pos = 12
    (n,) = _U32.unpack_from(data, pos)
    pos += 4 + n
    pos += (-(pos - 4)) % 4
    (count,) = _U32.unpack_from(data, pos)
    pos += 4
    names = []
    for _ in range(count):
        pos += (-(pos - 4)) % 4
        (n,) = _U32.unpack_from(data, pos)
        names.append(data[pos + 4:pos + 3 + n].decode())
        pos += 4 + n
    arrays = []
    for _ in range(3):
        pos += (-(pos - 4)) % 4
        (k,) = _U32.unpack_from(data, pos)
        pos += 4
        if k:
            pos += (-(pos - 4)) % 8
            arrays.append(np.frombuffer(data, dtype="<f8", count=k, offset=pos).astype(np.float64))
            pos += 8 * k
        else:
            arrays.append(np.empty(0))
    return sec * NS + nsec, names, arrays[0], arrays[1], arrays[2]


class StampedCodec:
    """Encoder of a Header-first message whose remaining fields are strings then float64s.

    Covers ``geometry_msgs/Vector3Stamped`` (3 doubles), ``AccelStamped`` and
    ``WrenchStamped`` (6), ``nav_msgs/Odometry`` (child_frame_id, then 7 + 36 + 6 + 36
    doubles: pose, pose covariance, twist, twist covariance).
    """

    def __init__(self, frame_id: str, n_doubles: int, strings=()):
        w = _Writer()
        w.u32(0)
        w.u32(0)
        w.string(frame_id)
        for s in strings:
            w.string(s)
        self.offset = w.doubles(n_doubles)
        self.n = n_doubles
        self._template = bytes(w.buf)

    def encode(self, ns: int, values) -> bytes:
        """Bytes of the message stamped ``ns`` with the ``n_doubles`` float64 ``values``."""
        buf = bytearray(self._template)
        _STAMP.pack_into(buf, 4, *divmod(int(ns), NS))
        v = np.ascontiguousarray(values, dtype="<f8")
        if v.shape != (self.n,):
            raise ValueError(f"StampedCodec: expected {self.n} values, got {v.shape}")
        buf[self.offset:self.offset + 8 * self.n] = v.tobytes()
        return bytes(buf)


def encode_clock(ns: int) -> bytes:
    """Serialised ``rosgraph_msgs/Clock`` at ``ns`` nanoseconds."""
    return HEADER + _STAMP.pack(*divmod(int(ns), NS))


ODOM_DOUBLES = 7 + 36 + 6 + 36


# the recorder feed (topics.FEED_TOPIC) --------------------------------------------------------
_FEED_PREFIX = HEADER + _U32.pack(0) + _U32.pack(0)  # MultiArrayLayout: no dims, data_offset 0


def feed_entry_prefix(topic: str) -> bytes:
    """The bytes that start every feed entry of ``topic``: ``uint8`` name length, the name."""
    name = topic.encode()
    if not 0 < len(name) < 256:
        raise ValueError(f"feed entry: topic name of {len(name)} bytes (1..255 allowed): {topic!r}")
    return bytes([len(name)]) + name


def feed_entry(prefix: bytes, data: bytes) -> bytes:
    """One feed entry: ``prefix`` (:func:`feed_entry_prefix`), ``uint32`` length, the CDR bytes."""
    return prefix + _U32.pack(len(data)) + data


def encode_feed(entries) -> bytes:
    """Serialised ``std_msgs/UInt8MultiArray`` whose ``data`` is the concatenated ``entries``
    (:func:`feed_entry`), in publication order."""
    payload = b"".join(entries)
    return _FEED_PREFIX + _U32.pack(len(payload)) + payload


def decode_feed(data: bytes) -> list[tuple[str, bytes]]:
    """``[(topic, CDR bytes)]`` of a serialised feed message, in order; malformed bytes raise
    ``ValueError``."""
    if len(data) < 16 or data[:4] != HEADER or _U32.unpack_from(data, 4)[0] != 0:
        raise ValueError("recorder feed: not a UInt8MultiArray without dimensions")
    (n,) = _U32.unpack_from(data, 12)
    pos, end = 16, 16 + n
    if not 0 <= len(data) - end < 4:  # a taken message is padded to a multiple of 4 bytes
        raise ValueError(f"recorder feed: data of {n} bytes in a message of {len(data)}")
    mv = memoryview(data)
    out = []
    while pos < end:
        k = data[pos]
        topic = bytes(mv[pos + 1:pos + 1 + k]).decode()
        pos += 1 + k
        if pos + 4 > end:
            raise ValueError("recorder feed: entry cut short")
        (size,) = _U32.unpack_from(data, pos)
        pos += 4
        if pos + size > end:
            raise ValueError("recorder feed: entry cut short")
        out.append((topic, bytes(mv[pos:pos + size])))
        pos += size
    return out


class FeedBlock:
    """The feed entries of one human-facing topic for a whole burst, built at once: ``m`` rows of
    ``prefix`` (:func:`feed_entry_prefix`), ``uint32`` length and the codec's message template,
    the stamps and float64 values written column-wise (the same bytes as ``m`` calls of the
    codec's ``encode`` wrapped in :func:`feed_entry`).

    Parameters
    ----------
    prefix : bytes
        The topic's entry prefix.
    codec : JointStateCodec or StampedCodec
        The topic's message layout.
    """

    def __init__(self, prefix: bytes, codec):
        template = codec._template
        head = prefix + _U32.pack(len(template))
        self.row = np.frombuffer(head + template, dtype=np.uint8)
        self.base = len(head)
        self._tiled = None
        if isinstance(codec, StampedCodec):
            self.blocks = [(codec.offset, codec.n)]
        else:
            self.blocks = [(off, size) for off, size in codec.offsets]

    def encode(self, ns, *values) -> bytes:
        """Entries of the messages stamped ``ns`` (int64 ns, shape (m,)) with, per float64 block
        of the layout (JointState: position, velocity, effort with a nonzero length; Stamped:
        its one block), an array of shape (m, block size)."""
        ns = np.asarray(ns, dtype=np.int64)
        m, b = len(ns), self.base
        if self._tiled is None or len(self._tiled) != m:  # a burst's size repeats: tiled once
            self._tiled = np.tile(self.row, (m, 1))
        rows = self._tiled.copy()
        sec, nsec = np.divmod(ns, NS)
        rows[:, b + 4:b + 8] = sec.astype("<i4").view(np.uint8).reshape(m, 4)
        rows[:, b + 8:b + 12] = nsec.astype("<u4").view(np.uint8).reshape(m, 4)
        blocks = [(off, size) for off, size in self.blocks if size]
        if len(values) != len(blocks):
            raise ValueError(f"FeedBlock: {len(blocks)} value blocks expected, got {len(values)}")
        for (off, size), v in zip(blocks, values, strict=True):
            v = np.ascontiguousarray(v, dtype="<f8").reshape(m, size)
            rows[:, b + off:b + off + 8 * size] = v.view(np.uint8).reshape(m, 8 * size)
        return rows.tobytes()


def physical_ns_array(t_s) -> np.ndarray:
    """:func:`..nodes.base.physical_ns` of each time in ``t_s`` (s): int64 ns, rounded half to even."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)
