"""rosbag2 bag folder written by ``rosbags.rosbag2.Writer`` with its MCAP storage.

``rosbags`` writes ``DIR/<DIR name>.mcap`` and ``DIR/metadata.yaml`` (rosbag2 metadata
version 9): the schemas (complete ``ros2msg`` definitions), the channels with their
``offered_qos_profiles``, the type hashes, the chunks with their message indexes, the summary
and the ``rosbag2`` metadata record. This module adds what the recorder promises on top of it:

* :meth:`BagWriter.flush` ends the open chunk and hands it to the file, so that a writer killed
  with SIGKILL leaves every flushed message in the file (``bag reindex`` recovers them);
* the chunk indexes wait for the summary in a temporary file (:mod:`.index_spool`), so memory
  stays flat however long the recording;
* a refused write (disk full, file-size limit) becomes one :class:`~.errors.BagWriteError`
  line, after which nothing more is written and :meth:`BagWriter.close` never raises;
* QoS profiles are accepted as rclpy ``QoSProfile`` objects or rosbag2 mappings
  (:mod:`.qos`), message types of any installed package (:mod:`.msgdefs`).

Feeding the writer without ROS (e.g. from the in-process runner)::

    from rclpy.serialization import serialize_message   # no rclpy.init() needed
    from geometry_msgs.msg import Vector3Stamped
    from dct_mount_sim.recording.bag_writer import BagWriter

    with BagWriter("bags/run1") as bag:                   # -> bags/run1/run1.mcap
        bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped", {"depth": 10})
        msg = Vector3Stamped()
        bag.write("/vehicle/jerk", serialize_message(msg), log_time_ns=1_000_000)
        bag.write_message("/vehicle/jerk", msg, log_time_ns=2_000_000)   # same, serialises
"""

from __future__ import annotations

import atexit
import contextlib
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import safe_yaml
from . import index_spool, msgdefs
from .errors import BagError, BagExistsError, BagWriteError
from .qos import qos_list

ROSBAG2_VERSION = 9
"""Metadata version written (rosbag2 Jazzy)."""


def default_bag_name(now: float | None = None) -> str:
    """rosbag2's default bag folder name, ``rosbag2_YYYY_MM_DD-HH_MM_SS``.

    Parameters
    ----------
    now : float, optional
        POSIX time [s]; default the current time. Local time is used, as rosbag2 does.
    """
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.localtime(now))


@dataclass
class TopicRecord:
    """One topic of a bag being written.

    Attributes
    ----------
    name : str
        Fully qualified topic name.
    type_name : str
        ``pkg/msg/Type``.
    type_hash : str
        ``RIHS01_...``.
    connection : rosbags.interfaces.Connection
        The ``rosbags`` connection messages are written to.
    message_count : int
        Messages written so far.
    """

    name: str
    type_name: str
    type_hash: str
    connection: Any
    message_count: int = 0


def _fsync(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


class BagWriter:
    """Write one rosbag2 bag folder (one MCAP file) through ``rosbags.rosbag2.Writer``.

    Parameters
    ----------
    dir : str or os.PathLike
        Bag folder to create. Must not exist, or be empty. The MCAP file is
        ``DIR/<folder name>.mcap`` (``rosbags``' naming).
    close_at_exit : bool
        Register :meth:`close` with :mod:`atexit` so that a normal interpreter exit (including
        ``sys.exit`` from a signal handler) still finishes the file.

    Raises
    ------
    BagExistsError
        If ``dir`` exists and is not empty (or is a file).
    BagError
        If the folder or file cannot be created, or the installed ``rosbags`` MCAP storage
        lacks what :meth:`flush` and the index spool need (an unknown ``rosbags`` version).

    Notes
    -----
    All methods are thread safe (one lock). :meth:`close` is idempotent. Times are integer
    nanoseconds (sim time when recording with ``use_sim_time``). ``rosbags`` stores one time
    per message: the MCAP ``publish_time`` equals the log time and ``sequence`` is 0.
    """

    def __init__(self, dir, *, close_at_exit: bool = True):
        from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

        self.path = Path(dir)
        if self.path.exists():
            if not self.path.is_dir():
                raise BagExistsError(f"bag {str(self.path)!r}: exists and is not a folder")
            if any(self.path.iterdir()):
                raise BagExistsError(f"bag {str(self.path)!r}: folder exists and is not empty")
        self.metadata_path = self.path / "metadata.yaml"
        self._lock = threading.Lock()
        self._topics: dict[str, TopicRecord] = {}
        self._count = 0
        self._closed = False
        self.write_error: str | None = None
        """One-line reason once a write to the file failed (disk full, file-size limit); later
        writes raise :class:`~.errors.BagWriteError` with it."""
        try:
            if self.path.exists():
                self.path.rmdir()  # empty: rosbags creates the folder itself
            self._bag = Writer(self.path, version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.MCAP)
            self._bag.open()
        except WriterError as exc:
            raise BagError(f"bag {str(self.path)!r}: {exc}") from None
        except OSError as exc:
            raise BagError(f"bag {str(self.path)!r}: cannot create ({exc.strerror or exc})") from None
        self._storage = self._bag.storage
        self.mcap_path = Path(self._storage.path)
        msgdefs.typestore()  # built now (about 1 s), not when the first message arrives
        try:
            self._check_storage()
            # chunk indexes on disk until close: memory stays flat however long the recording
            self._index_spool = index_spool.install(self._storage)
        except (RuntimeError, OSError) as exc:
            self._closed = True
            self._abort()
            raise BagError(f"bag {str(self.path)!r}: {exc}") from None
        self._close_at_exit = close_at_exit
        if close_at_exit:
            atexit.register(self.close)

    def _check_storage(self) -> None:
        """``flush`` ends the open chunk through the MCAP storage's ``close_chunk`` and its
        pending ``chunk``: refuse a ``rosbags`` whose storage has neither, rather than lose the
        crash bound silently."""
        s = self._storage
        if not (callable(getattr(s, "close_chunk", None)) and hasattr(getattr(s, "chunk", None), "msgs")
                and hasattr(s, "bio")):
            raise RuntimeError("rosbags MCAP storage without close_chunk/chunk/bio (unsupported rosbags "
                               "version); the recorder could not end its chunks on time")

    # ------------------------------------------------------------------ API
    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    @property
    def topics(self) -> dict[str, TopicRecord]:
        """Topics added so far, by name (a copy)."""
        with self._lock:
            return dict(self._topics)

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._count

    def add_topic(self, name: str, type_name: str, qos_profile_dict: Any = None, *,
                  schema_text: str | None = None, type_hash: str | None = None) -> TopicRecord:
        """Declare a topic (MCAP schema + channel). Adding the same topic/type again is a no-op.

        Parameters
        ----------
        name : str
            Fully qualified topic name (starts with ``/``).
        type_name : str
            ``pkg/msg/Type``.
        qos_profile_dict : dict, rclpy QoSProfile, list of those, or None
            Offered QoS of the publisher(s) (see :func:`.qos.qos_list`); None = rclpy defaults.
        schema_text : str, optional
            Complete ``ros2msg`` definition (kept verbatim, e.g. when rebuilding a bag); default:
            ``rosbags``' type store.
        type_hash : str, optional
            ``RIHS01_...``; default (or ``""``): ``rosbags``' type store.

        Returns
        -------
        TopicRecord

        Raises
        ------
        BagError
            Closed writer, bad topic name, topic already added with another type, or unknown
            message type.
        """
        from rosbags.rosbag2 import WriterError
        from rosbags.rosbag2.metadata import parse_qos

        if not isinstance(name, str) or not name.startswith("/") or len(name) < 2:
            raise BagError(f"bag {str(self.path)!r}: topic {name!r} is not a fully qualified name")
        try:
            full_type = msgdefs.parse_type_name(type_name).full
            profiles = parse_qos(qos_list(qos_profile_dict))
        except (msgdefs.MessageDefinitionError, ValueError) as exc:
            raise BagError(f"bag {str(self.path)!r}: topic {name}: {exc}") from None
        with self._lock:
            self._check_open()
            existing = self._topics.get(name)
            if existing is not None:
                if existing.type_name != full_type:
                    raise BagError(
                        f"bag {str(self.path)!r}: topic {name} already added with type "
                        f"{existing.type_name}, not {full_type}"
                    )
                return existing
            try:
                if schema_text is None:
                    schema_text, digest = msgdefs.definition(full_type)
                    type_hash = type_hash or digest
                elif not type_hash:  # a kept definition (a rebuilt bag): its hash, installed or not
                    type_hash = msgdefs.hash_of_definition(full_type, schema_text)
                conn = self._bag.add_connection(name, full_type, msgdef=schema_text, rihs01=type_hash,
                                                offered_qos_profiles=profiles)
            except msgdefs.MessageDefinitionError as exc:
                raise BagError(f"bag {str(self.path)!r}: topic {name}: {exc}") from None
            except WriterError as exc:
                raise BagError(f"bag {str(self.path)!r}: topic {name}: {exc}") from None
            rec = TopicRecord(name, full_type, type_hash, conn)
            self._topics[name] = rec
            return rec

    def write(self, topic: str, serialized_cdr_bytes, log_time_ns: int) -> None:
        """Append one serialised message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        serialized_cdr_bytes : bytes-like
            CDR payload with its 4-byte encapsulation header (``rclpy.serialization
            .serialize_message`` output, or what a ``raw=True`` subscription receives).
        log_time_ns : int
            Receive time [ns] (message order in the bag); >= 0.

        Raises
        ------
        BagError
            Closed writer, unknown topic, non-bytes payload or negative time.
        BagWriteError
            The disk refused a write (then and for every later call).
        """
        if not isinstance(serialized_cdr_bytes, (bytes, bytearray, memoryview)):
            raise BagError(
                f"bag {str(self.path)!r}: topic {topic}: payload is {type(serialized_cdr_bytes).__name__}, "
                "not serialised bytes"
            )
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise BagError(f"bag {str(self.path)!r}: topic {topic}: negative time")
        with self._lock:
            self._check_open()
            rec = self._topics.get(topic)
            if rec is None:
                raise BagError(f"bag {str(self.path)!r}: topic {topic!r} was not added (add_topic first)")
            if self.write_error is not None:
                raise BagWriteError(self.write_error)
            try:
                self._bag.write(rec.connection, log_time_ns, serialized_cdr_bytes)
            except OSError as exc:  # disk full (ENOSPC), file-size limit (EFBIG), I/O error
                raise self._refuse(exc) from None
            rec.message_count += 1
            self._count += 1

    def write_message(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Serialise an rclpy message with ``rclpy.serialization.serialize_message`` and write it.

        The topic is added with the message's type (default QoS) if it was not added yet.
        """
        from rclpy.serialization import serialize_message

        if topic not in self._topics:
            cls = type(msg)
            self.add_topic(topic, f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}")
        self.write(topic, serialize_message(msg), log_time_ns)

    def flush(self) -> None:
        """End the chunk in progress and hand the file everything written so far (no fsync).

        What is flushed survives a killed writer process: ``bag reindex`` recovers it. Raises
        :class:`~.errors.BagWriteError` when the disk refuses the write.
        """
        with self._lock:
            if self._closed or self.write_error is not None:
                return
            try:
                if self._storage.chunk.msgs:  # a chunk without messages stays open
                    self._storage.close_chunk()
                self._storage.bio.flush()
            except OSError as exc:
                raise self._refuse(exc) from None

    def metadata(self) -> dict:
        """The ``metadata.yaml`` document ``rosbags`` wrote at :meth:`close`.

        Raises
        ------
        BagError
            Before :meth:`close`, or when the bag was not finished (:attr:`write_error`).
        """
        if not self._closed or not self.metadata_path.is_file():
            raise BagError(f"bag {str(self.path)!r}: no metadata.yaml (bag not closed or not finished)")
        return safe_yaml.load_text(self.metadata_path.read_text(encoding="utf-8"))

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml`` (``rosbags``), then
        force both to the disk.

        Idempotent; safe from ``atexit``; never raises for the disk. After a refused write
        (:attr:`write_error`, also when the disk refuses the summary itself) the file is closed
        as it is, without ``metadata.yaml`` (its counts would include messages that never
        reached the disk: ``bag reindex`` rebuilds both from the file); callers report
        :attr:`write_error`.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._close_at_exit:
                atexit.unregister(self.close)
            try:
                if self.write_error is None:
                    try:
                        self._bag.close()
                        _fsync(self.mcap_path)
                        _fsync(self.metadata_path)
                        return
                    except OSError as exc:
                        self._refuse(exc)
                self._abort()
            finally:
                self._index_spool.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # last resort: never leave an unfinished file behind
        try:
            if not self._closed:
                self.close()
        except Exception:  # noqa: BLE001
            pass

    # ------------------------------------------------------------ internals
    def _abort(self) -> None:
        """Close the file as it is, without summary (``rosbags``' ``Writer.abort``; idempotent).
        After a refused write the buffered file's last flush fails again: it still closes its
        descriptor, and what it held cannot go."""
        with contextlib.suppress(OSError):
            self._bag.abort()

    def _refuse(self, exc: OSError) -> BagWriteError:
        """Record the disk's refusal ``exc`` as :attr:`write_error` (one line naming the disk);
        returns the error to raise."""
        where = self.path.resolve()
        while not os.path.ismount(where) and where != where.parent:
            where = where.parent
        self.write_error = (f"bag {str(self.path)!r}: writing failed on the disk mounted at {where} "
                            f"({exc.strerror or exc}) after {self._count} message(s); recording stopped")
        return BagWriteError(self.write_error)

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {str(self.path)!r}: writer is closed")
