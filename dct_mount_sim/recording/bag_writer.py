"""rosbag2-layout MCAP writer: ``DIR/<NAME>_0.mcap`` + ``DIR/metadata.yaml``.

What is written matches ``ros2 bag record -s mcap`` (Jazzy, rosbag2 metadata version 9):

* MCAP header profile ``ros2``; one Schema per message type (name ``pkg/msg/Type``, encoding
  ``ros2msg``, data = complete ``.msg`` definition, see :mod:`.msgdefs`); one Channel per topic
  (message encoding ``cdr``, metadata ``offered_qos_profiles`` = YAML string of the QoS list and
  ``topic_type_hash`` = ``RIHS01_...``); messages in chunks of at most 768 KiB, uncompressed,
  with message indexes, chunk indexes, statistics and summary offsets; at close a Metadata
  record ``rosbag2`` whose key ``serialized_metadata`` holds the metadata YAML.
* ``metadata.yaml`` written at close, atomically (temporary file + rename).

Feeding the writer without ROS (e.g. from the in-process runner)::

    from rclpy.serialization import serialize_message   # no rclpy.init() needed
    from geometry_msgs.msg import Vector3Stamped
    from dct_mount_sim.recording.bag_writer import BagWriter

    with BagWriter("bags/run1") as bag:                   # -> bags/run1/run1_0.mcap
        bag.add_topic("/vehicle/jerk", "geometry_msgs/msg/Vector3Stamped", {"depth": 10})
        msg = Vector3Stamped()
        bag.write("/vehicle/jerk", serialize_message(msg), log_time_ns=1_000_000)
        bag.write_message("/vehicle/jerk", msg, log_time_ns=2_000_000)   # same, serialises
"""

from __future__ import annotations

import atexit
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from .. import __version__
from ..atomic import write_text_atomic as _write_text_atomic
from . import index_spool, msgdefs
from .errors import BagError, BagExistsError, BagWriteError
from .qos import dump_qos_list, qos_list

CHUNK_SIZE = 768 * 1024
"""Chunk size in bytes (rosbag2's default for MCAP)."""
ROSBAG2_VERSION = 9
"""Metadata version written (rosbag2 Jazzy)."""
ROS_DISTRO = "jazzy"


def default_bag_name(now: float | None = None) -> str:
    """rosbag2's default bag folder name, ``rosbag2_YYYY_MM_DD-HH_MM_SS``.

    Parameters
    ----------
    now : float, optional
        POSIX time [s]; default the current time. Local time is used, as rosbag2 does.
    """
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.localtime(now))


class _YamlDumper(yaml.SafeDumper):
    """SafeDumper writing ``~`` for null like yaml-cpp does."""


_YamlDumper.add_representer(
    type(None), lambda dumper, _v: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)


def dump_yaml(doc: Any) -> str:
    """YAML text in block style, key order kept, ``~`` for null."""
    return yaml.dump(doc, Dumper=_YamlDumper, sort_keys=False, default_flow_style=False, allow_unicode=True)


def write_text_atomic(path: Path, text: str) -> None:
    """``metadata.yaml`` and other bag text: atomic, and forced to the disk (``fsync``)."""
    _write_text_atomic(path, text, fsync=True)


@dataclass
class TopicRecord:
    """One topic of a bag being written.

    Attributes
    ----------
    name : str
        Fully qualified topic name.
    type_name : str
        ``pkg/msg/Type``.
    qos_profiles : list of dict
        Offered QoS profiles (rosbag2 mappings).
    type_hash : str
        ``RIHS01_...`` or ``""``.
    channel_id : int
        MCAP channel id.
    message_count : int
        Messages written so far.
    """

    name: str
    type_name: str
    qos_profiles: list[dict]
    type_hash: str
    channel_id: int
    message_count: int = 0
    first_ns: int | None = field(default=None, repr=False)


class BagWriter:
    """Write one rosbag2 bag folder with a single MCAP file.

    Parameters
    ----------
    dir : str or os.PathLike
        Bag folder to create. Must not exist, or be empty.
    name : str, optional
        File stem: the MCAP file is ``DIR/<name>_0.mcap``. Default: the folder's name.
    chunk_size : int
        MCAP chunk size in bytes (default 768 KiB).
    close_at_exit : bool
        Register :meth:`close` with :mod:`atexit` so that a normal interpreter exit (including
        ``sys.exit`` from a signal handler) still finishes the file.

    Raises
    ------
    BagExistsError
        If ``dir`` exists and is not empty (or is a file).
    BagError
        If the folder or file cannot be created.

    Notes
    -----
    All methods are thread safe (one lock). :meth:`close` is idempotent. Times are integer
    nanoseconds (sim time when recording with ``use_sim_time``).
    """

    def __init__(self, dir, name: str | None = None, *, chunk_size: int = CHUNK_SIZE,
                 close_at_exit: bool = True):
        self.path = Path(dir)
        self.name = name if name is not None else self.path.resolve().name
        if not self.name or "/" in self.name or self.name in (".", ".."):
            raise BagError(f"bag {str(self.path)!r}: bad file name {self.name!r}")
        if self.path.exists():
            if not self.path.is_dir():
                raise BagExistsError(f"bag {str(self.path)!r}: exists and is not a folder")
            if any(self.path.iterdir()):
                raise BagExistsError(f"bag {str(self.path)!r}: folder exists and is not empty")
        self.mcap_path = self.path / f"{self.name}_0.mcap"
        self.metadata_path = self.path / "metadata.yaml"
        self._lock = threading.Lock()
        self._topics: dict[str, TopicRecord] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._count = 0
        self._closed = False
        self.write_error: str | None = None
        """One-line reason once a write to the file failed (disk full, file-size limit); later
        writes raise :class:`~.errors.BagWriteError` with it."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._file = open(self.mcap_path, "xb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"bag {str(self.path)!r}: cannot create ({exc.strerror or exc})") from None
        self._writer = Writer(
            self._file,
            chunk_size=chunk_size,
            compression=CompressionType.NONE,
            index_types=IndexType.ALL,
            repeat_channels=True,
            repeat_schemas=True,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
            enable_crcs=True,
        )
        try:
            # chunk indexes on disk until close: memory stays flat however long the recording
            self._index_spool = index_spool.install(self._writer)
        except (RuntimeError, OSError) as exc:
            self._closed = True
            self._file.close()
            raise BagError(f"bag {str(self.path)!r}: {exc}") from None
        import mcap

        try:
            self._writer.start(
                profile="ros2",
                library=f"dct_mount_sim {__version__}; mcap-python {getattr(mcap, '__version__', '?')}",
            )
        except OSError as exc:
            self._closed = True
            self._file.close()
            raise BagError(f"bag {str(self.path)!r}: cannot write ({exc.strerror or exc})") from None
        self._close_at_exit = close_at_exit
        if close_at_exit:
            atexit.register(self.close)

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
                  schema_text: str | None = None, type_hash: str | None = None) -> int:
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
            Complete ``ros2msg`` definition; default: built from the installed ``.msg`` files.
        type_hash : str, optional
            ``RIHS01_...``; default: from the installed type description.

        Returns
        -------
        int
            MCAP channel id.

        Raises
        ------
        BagError
            Closed writer, bad topic name, topic already added with another type, or unknown
            message type.
        """
        if not isinstance(name, str) or not name.startswith("/") or len(name) < 2:
            raise BagError(f"bag {str(self.path)!r}: topic {name!r} is not a fully qualified name")
        try:
            t = msgdefs.parse_type_name(type_name)
        except msgdefs.MessageDefinitionError as exc:
            raise BagError(f"bag {str(self.path)!r}: topic {name}: {exc}") from None
        full_type = t.full
        try:
            profiles = qos_list(qos_profile_dict)
        except ValueError as exc:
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
                return existing.channel_id
            if type_hash is None:
                type_hash = msgdefs.type_hash(full_type)
            schema_id = self._schemas.get(full_type)
            if schema_id is None:
                if schema_text is None:
                    try:
                        schema_text = msgdefs.full_text(full_type)
                    except msgdefs.MessageDefinitionError as exc:
                        raise BagError(f"bag {str(self.path)!r}: topic {name}: {exc}") from None
                schema_id = self._writer.register_schema(
                    name=full_type, encoding="ros2msg", data=schema_text.encode("utf-8")
                )
                self._schemas[full_type] = schema_id
            channel_id = self._writer.register_channel(
                topic=name,
                message_encoding="cdr",
                schema_id=schema_id,
                metadata={"offered_qos_profiles": dump_qos_list(profiles), "topic_type_hash": type_hash},
            )
            self._topics[name] = TopicRecord(name, full_type, profiles, type_hash, channel_id)
            return channel_id

    def write(self, topic: str, serialized_cdr_bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int = 0) -> None:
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
        publish_time_ns : int, optional
            Source time [ns]; default ``log_time_ns`` (MCAP's rule when unknown).
        sequence : int
            Publisher sequence number, 0 if unknown.

        Raises
        ------
        BagError
            Closed writer, unknown topic, non-bytes payload or negative time.
        """
        if isinstance(serialized_cdr_bytes, (bytearray, memoryview)):
            serialized_cdr_bytes = bytes(serialized_cdr_bytes)
        if not isinstance(serialized_cdr_bytes, bytes):
            raise BagError(
                f"bag {str(self.path)!r}: topic {topic}: payload is {type(serialized_cdr_bytes).__name__}, "
                "not serialised bytes"
            )
        log_time_ns = int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(f"bag {str(self.path)!r}: topic {topic}: negative time")
        with self._lock:
            self._check_open()
            rec = self._topics.get(topic)
            if rec is None:
                raise BagError(f"bag {str(self.path)!r}: topic {topic!r} was not added (add_topic first)")
            if self.write_error is not None:
                raise BagWriteError(self.write_error)
            try:
                self._writer.add_message(
                    channel_id=rec.channel_id,
                    log_time=log_time_ns,
                    data=serialized_cdr_bytes,
                    publish_time=publish_time_ns,
                    sequence=int(sequence) & 0xFFFFFFFF,
                )
            except OSError as exc:  # disk full (ENOSPC), file-size limit (EFBIG), I/O error
                self.write_error = self._describe_write_error(exc)
                raise BagWriteError(self.write_error) from None
            rec.message_count += 1
            self._count += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
            self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)

    def write_message(self, topic: str, msg: Any, log_time_ns: int,
                      publish_time_ns: int | None = None) -> None:
        """Serialise an rclpy message with ``rclpy.serialization.serialize_message`` and write it.

        The topic is added with the message's type (default QoS) if it was not added yet.

        Parameters
        ----------
        topic : str
        msg : rclpy message instance
        log_time_ns : int
            Receive time [ns].
        publish_time_ns : int, optional
            Source time [ns]; default ``log_time_ns``.
        """
        from rclpy.serialization import serialize_message

        if topic not in self._topics:
            cls = type(msg)
            self.add_topic(topic, f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}")
        self.write(topic, serialize_message(msg), log_time_ns, publish_time_ns)

    def flush(self) -> None:
        """Finish the chunk in progress and hand the file everything written so far (no fsync).

        What is flushed survives a killed writer process: ``bag reindex`` recovers it. Raises
        :class:`~.errors.BagWriteError` when the disk refuses the write.
        """
        with self._lock:
            if self._closed or self.write_error is not None:
                return
            flush = getattr(self._writer, "flush", None)  # mcap >= 1.6
            try:
                if flush is not None:
                    flush()
                else:
                    self._file.flush()
            except OSError as exc:
                self.write_error = self._describe_write_error(exc)
                raise BagWriteError(self.write_error) from None

    def metadata(self) -> dict:
        """The ``rosbag2_bagfile_information`` document for the bag as written so far.

        Returns
        -------
        dict
            ``{"rosbag2_bagfile_information": {...}}`` (version 9 layout).
        """
        with self._lock:
            return self._metadata_locked()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer), close it, write ``metadata.yaml``.

        Idempotent; safe from ``atexit``. If finishing the MCAP fails the file is still closed
        and the error is raised.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._close_at_exit:
                atexit.unregister(self.close)
            doc = self._metadata_locked()
            text = dump_yaml(doc)
            if self.write_error is not None:
                # the disk refused a write: finish what still fits, never raise again; no
                # metadata.yaml (its counts would include messages that never reached the disk):
                # the recorder reports write_error and `bag reindex` rebuilds both from the file
                try:
                    self._writer.finish()
                except (OSError, ValueError):
                    pass
                try:
                    self._file.close()
                except OSError:
                    pass
                self._index_spool.close()
                return
            try:
                self._writer.add_metadata("rosbag2", {"serialized_metadata": text})
                self._writer.finish()
                self._file.flush()
                os.fsync(self._file.fileno())
            finally:
                self._file.close()
                self._index_spool.close()
            write_text_atomic(self.metadata_path, text)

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
    def _describe_write_error(self, exc: OSError) -> str:
        where = self.path.resolve()
        while not os.path.ismount(where) and where != where.parent:
            where = where.parent
        return (f"bag {str(self.path)!r}: writing failed on the disk mounted at {where} "
                f"({exc.strerror or exc}) after {self._count} message(s); recording stopped")

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {str(self.path)!r}: writer is closed")

    def _metadata_locked(self) -> dict:
        start = self._start_ns if self._start_ns is not None else 0
        duration = (self._end_ns - self._start_ns) if self._start_ns is not None else 0
        file_name = self.mcap_path.name
        topics = [
            {
                "topic_metadata": {
                    "name": rec.name,
                    "type": rec.type_name,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": rec.qos_profiles,
                    "type_description_hash": rec.type_hash,
                },
                "message_count": rec.message_count,
            }
            for rec in self._topics.values()
        ]
        info = {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [file_name],
            "files": [
                {
                    "path": file_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": self._count,
                }
            ],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }
        return {"rosbag2_bagfile_information": info}
