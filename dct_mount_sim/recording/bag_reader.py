"""Read rosbag2 MCAP bags: a bag folder (``metadata.yaml`` + ``*.mcap``) or a bare ``.mcap``.

Works on bags written by :class:`.bag_writer.BagWriter` and on any rosbag2 MCAP (several
split files are merged in log-time order).

* Indexed files (summary with chunk indexes, what rosbag2 and :class:`BagWriter` write) are
  read through their indexes, messages in log-time order.
* A file without footer/summary (its writer was killed) is read sequentially up to the last
  complete record, with a :class:`~.errors.TruncatedBagWarning`; its messages are sorted by
  log time in memory.
* A file that is not MCAP, or a finished MCAP without chunk indexes (unindexed), raises
  :class:`~.errors.BagError` with a one-line reason.

Example::

    from dct_mount_sim.recording.bag_reader import BagReader

    with BagReader("bags/run1") as bag:
        for name, info in bag.topics.items():
            print(name, info.type_name, info.message_count)
        for m in bag.messages(topics=["/vehicle/jerk"]):
            print(m.log_time_ns, m.message.vector.x)       # m.data: the CDR bytes
"""

from __future__ import annotations

import heapq
import os
import struct
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, MessageIndex, Metadata, Schema

from .. import safe_yaml
from . import mcap_scan, msgdefs
from .errors import BagError, DamagedChunkWarning, TruncatedBagWarning
from .qos import parse_qos_list

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name : str
        Topic name.
    type_name : str
        ``pkg/msg/Type`` (MCAP schema name), ``""`` if the channel has no schema.
    message_count : int
        Messages on the topic (over all files).
    message_encoding : str
        Channel message encoding, ``"cdr"`` for rosbag2.
    schema_encoding : str
        ``"ros2msg"`` (or ``"ros2idl"``).
    schema_text : str
        Complete message definition stored in the bag.
    qos_profiles : list of dict
        Offered QoS profiles recorded for the topic.
    type_hash : str
        ``RIHS01_...`` or ``""``.
    """

    name: str
    type_name: str
    message_count: int
    message_encoding: str = "cdr"
    schema_encoding: str = "ros2msg"
    schema_text: str = ""
    qos_profiles: list = field(default_factory=list, compare=False)
    type_hash: str = ""


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes
    ----------
    topic : str
    type_name : str
        ``pkg/msg/Type``.
    log_time_ns : int
        Receive time [ns] (the bag's order).
    publish_time_ns : int
        Source time [ns].
    sequence : int
        Publisher sequence number (0 if unknown).
    data : bytes
        Serialised CDR payload.
    message : object or None
        Deserialised rclpy message, or None when read with ``raw=True``.
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    message: Any = None


class _McapFile:
    """One MCAP file: its schemas, channels, counts and an ordered message iterator."""

    def __init__(self, path: Path):
        self.path = path
        self.truncated = False
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.counts: dict[int, int] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.metadata: dict[str, dict[str, str]] = {}
        self.damaged_chunks: list[mcap_scan.ChunkReport] = []
        self._memory: list[Message] | None = None
        try:
            self._f = open(path, "rb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"bag file {str(path)!r}: cannot open ({exc.strerror or exc})") from None
        try:
            self._open()
        except BaseException:
            self._f.close()
            raise

    # The file is MCAP if it starts with the magic; it is finished if it also ends with it.
    def _open(self) -> None:
        size = os.fstat(self._f.fileno()).st_size
        head = self._f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagError(f"bag file {str(self.path)!r}: not an MCAP file (bad magic bytes)")
        finished = False
        if size >= 2 * len(MCAP_MAGIC) + _FOOTER_RECORD_SIZE:
            self._f.seek(size - len(MCAP_MAGIC))
            finished = self._f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
        if finished:
            self._open_indexed()
        else:
            self._open_truncated()

    def _open_indexed(self) -> None:
        self._f.seek(0)
        reader = SeekingReader(self._f)
        try:
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError) as exc:
            raise BagError(f"bag file {str(self.path)!r}: corrupt MCAP summary ({exc})") from None
        stats = summary.statistics if summary is not None else None
        if summary is None or stats is None or (not summary.chunk_indexes and stats.message_count > 0):
            raise BagError(
                f"bag file {str(self.path)!r}: MCAP file is unindexed (no summary with chunk indexes "
                "and statistics); re-write it with an indexing writer (e.g. `mcap recover`)"
            )
        self._reader = reader
        self.schemas = dict(summary.schemas)
        self.channels = dict(summary.channels)
        self.counts = {cid: int(n) for cid, n in stats.channel_message_counts.items()}
        if stats.message_count > 0:
            self.start_ns, self.end_ns = int(stats.message_start_time), int(stats.message_end_time)
        self._check_chunks(summary)
        try:
            for rec in reader.iter_metadata():
                self.metadata[rec.name] = dict(rec.metadata)
        except (McapError, struct.error, ValueError, EOFError):
            pass

    def _check_chunks(self, summary) -> None:
        """Check every indexed chunk's CRC; a damaged chunk is dropped from the index (its messages
        are not read, the rest plays) with a :class:`~.errors.DamagedChunkWarning` naming it."""
        bad = []
        for i, index in enumerate(summary.chunk_indexes):
            rep = mcap_scan.check_chunk(self._f, i, index)
            if rep.error is not None:
                bad.append((rep, index))
        if not bad:
            return
        for rep, index in bad:
            lost = 0
            for cid, off in index.message_index_offsets.items():
                try:
                    self._f.seek(off + 9)
                    n = len(MessageIndex.read(ReadDataStream(self._f)).records)
                except Exception:  # noqa: BLE001 - an unreadable index: count unknown
                    continue
                lost += n
                if cid in self.counts:
                    self.counts[cid] = max(0, self.counts[cid] - n)
            self.damaged_chunks.append(rep)
            warnings.warn(f"{rep.describe(self.path)}; skipped its {lost} message(s), reading the rest",
                          DamagedChunkWarning, stacklevel=5)
        dropped = {id(index) for _rep, index in bad}
        summary.chunk_indexes[:] = [c for c in summary.chunk_indexes if id(c) not in dropped]
        if summary.chunk_indexes:
            self.start_ns = min(c.message_start_time for c in summary.chunk_indexes)
            self.end_ns = max(c.message_end_time for c in summary.chunk_indexes)
        else:
            self.start_ns = self.end_ns = None

    def _open_truncated(self) -> None:
        self.truncated = True
        messages: list[Message] = []
        scan = mcap_scan.ScanResult()
        try:
            for _off, rec in mcap_scan.walk(self._f, scan):
                if isinstance(rec, Schema):
                    self.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    self.channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if rec.channel_id in self.channels:
                        messages.append(rec)
                elif isinstance(rec, Metadata):
                    self.metadata[rec.name] = dict(rec.metadata)
        except ValueError as exc:
            raise BagError(f"bag file {str(self.path)!r}: {exc}") from None
        for rep in scan.chunks:
            if rep.error is not None:
                self.damaged_chunks.append(rep)
                warnings.warn(f"{rep.describe(self.path)}; skipped it, reading the rest", DamagedChunkWarning,
                              stacklevel=4)
        messages.sort(key=lambda m: m.log_time)  # stable: file order among equal times
        self._memory = messages
        for m in messages:
            self.counts[m.channel_id] = self.counts.get(m.channel_id, 0) + 1
        if messages:
            self.start_ns, self.end_ns = messages[0].log_time, messages[-1].log_time
        if not scan.footer:
            reason = "no MCAP footer/summary (writer did not finish)"
        else:
            reason = f"file cut short: it ends {scan.size - scan.end_offset} byte(s) into its closing magic"
        warnings.warn(
            f"bag file {str(self.path)!r}: {reason}; read {len(messages)} message(s) from its readable part "
            f"(bytes 0..{scan.end_offset} of {scan.size}); `dct-mount-sim bag reindex` rebuilds its index",
            TruncatedBagWarning,
            stacklevel=4,
        )

    def iter_messages(self, channel_ids: set[int], start_ns: int | None, end_ns: int | None
                      ) -> Iterator[tuple[Channel, Message]]:
        """(channel, message) pairs of the given channels in log-time order, start <= t < end."""
        if self._memory is not None:
            for m in self._memory:
                if m.channel_id not in channel_ids:
                    continue
                if start_ns is not None and m.log_time < start_ns:
                    continue
                if end_ns is not None and m.log_time >= end_ns:
                    continue
                yield self.channels[m.channel_id], m
            return
        topics = sorted({self.channels[c].topic for c in channel_ids})
        if not topics:
            return
        try:
            for _schema, channel, message in self._reader.iter_messages(
                topics=topics, log_time_order=True, starting_at=start_ns, ending_before=end_ns
            ):
                if channel.id in channel_ids:
                    yield channel, message
        except (McapError, struct.error, EOFError, ValueError) as exc:
            raise BagError(f"bag file {str(self.path)!r}: corrupt chunk ({exc})") from None

    def close(self) -> None:
        self._f.close()


def _inside_bag(folder: Path, meta_path: Path, rel) -> Path:
    """``folder / rel`` for a ``relative_file_paths`` entry, or BagError if it leaves the folder."""
    if not isinstance(rel, str) or not rel:
        raise BagError(f"bag metadata {str(meta_path)!r}: relative_file_paths entry {rel!r} is not a file name")
    r = Path(rel)
    if r.is_absolute() or ".." in r.parts:
        raise BagError(f"bag metadata {str(meta_path)!r}: relative_file_paths entry {rel!r} points outside "
                       "the bag folder (absolute or '..')")
    p = folder / r
    if p.exists() and not p.resolve().is_relative_to(folder.resolve()):
        raise BagError(f"bag metadata {str(meta_path)!r}: relative_file_paths entry {rel!r} leads outside "
                       "the bag folder (through a link)")
    return p


def _load_metadata_yaml(path: Path) -> dict:
    try:
        doc = safe_yaml.load_file(path)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"bag metadata {str(path)!r}: cannot read ({reason})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag metadata {str(path)!r}: no rosbag2_bagfile_information mapping")
    storage = info.get("storage_identifier")
    if storage != "mcap":
        raise BagError(f"bag metadata {str(path)!r}: storage {storage!r} is not supported (only mcap)")
    if info.get("compression_mode") not in (None, "", "NONE", "none"):
        raise BagError(
            f"bag metadata {str(path)!r}: rosbag2 file compression {info.get('compression_format')!r} "
            "is not supported (MCAP chunk compression is)"
        )
    return info


class BagReader:
    """Open a bag folder or a bare ``.mcap`` file for reading.

    Parameters
    ----------
    path : str or os.PathLike
        Bag folder (with ``metadata.yaml``, or just ``*.mcap`` files) or one ``.mcap`` file.

    Attributes
    ----------
    path : pathlib.Path
    files : list of pathlib.Path
        MCAP files read, in bag order.
    metadata : dict or None
        ``rosbag2_bagfile_information`` from ``metadata.yaml`` (or from the ``rosbag2`` MCAP
        metadata record of a bare file), None if neither exists.
    truncated : bool
        True if some file had no footer/summary.
    damaged_chunks : list of mcap_scan.ChunkReport
        Chunks that failed their CRC check or did not unpack (skipped, each with a
        :class:`~.errors.DamagedChunkWarning`).

    Raises
    ------
    BagError
        Missing path, no MCAP file, a file that is not MCAP or is unindexed, bad metadata.yaml.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.metadata: dict | None = None
        self._files: list[_McapFile] = []
        if self.path.is_dir():
            meta_path = self.path / "metadata.yaml"
            if meta_path.is_file():
                self.metadata = _load_metadata_yaml(meta_path)
                rel = self.metadata.get("relative_file_paths") or []
                paths = []
                for r in rel:
                    p = _inside_bag(self.path, meta_path, r)
                    paths.append(p if p.exists() else self.path / Path(r).name)
                missing = [str(p) for p in paths if not p.is_file()]
                if missing:
                    raise BagError(
                        f"bag {str(self.path)!r}: files listed in metadata.yaml missing: {missing}"
                    )
            else:
                paths = sorted(self.path.glob("*.mcap"))
            if not paths:
                raise BagError(f"bag {str(self.path)!r}: no .mcap file in the folder")
        elif self.path.is_file():
            paths = [self.path]
        else:
            raise BagError(f"bag {str(self.path)!r}: no such file or folder")
        self.files = paths
        try:
            for p in paths:
                self._files.append(_McapFile(p))
        except BaseException:
            self.close()
            raise
        if self.metadata is None:
            for f in self._files:
                text = f.metadata.get("rosbag2", {}).get("serialized_metadata")
                if text:
                    try:
                        doc = safe_yaml.load_text(text)
                        # rosbag2 wraps the mapping in rosbag2_bagfile_information, rosbags does not
                        self.metadata = doc.get("rosbag2_bagfile_information", doc if "version" in doc else None)
                    except (yaml.YAMLError, AttributeError):
                        pass
                    break
        self.truncated = any(f.truncated for f in self._files)
        self.damaged_chunks = [c for f in self._files for c in f.damaged_chunks]
        self.topics = self._collect_topics()
        self._classes: dict[str, type] = {}

    def _collect_topics(self) -> dict[str, TopicInfo]:
        meta_topics: dict[str, dict] = {}
        for t in (self.metadata or {}).get("topics_with_message_count") or []:
            try:
                meta_topics[t["topic_metadata"]["name"]] = t
            except (KeyError, TypeError):
                continue
        acc: dict[str, dict] = {}
        for f in self._files:
            for cid, ch in f.channels.items():
                schema = f.schemas.get(ch.schema_id)
                entry = acc.setdefault(
                    ch.topic,
                    {
                        "type_name": schema.name if schema else "",
                        "message_count": 0,
                        "message_encoding": ch.message_encoding,
                        "schema_encoding": schema.encoding if schema else "",
                        "schema_text": schema.data.decode("utf-8", "replace") if schema else "",
                        "qos_profiles": parse_qos_list(ch.metadata.get("offered_qos_profiles")),
                        "type_hash": ch.metadata.get("topic_type_hash", ""),
                    },
                )
                entry["message_count"] += f.counts.get(cid, 0)
        for name, t in meta_topics.items():  # topics listed with no channel (no message)
            if name not in acc:
                tm = t["topic_metadata"]
                acc[name] = {
                    "type_name": tm.get("type", ""),
                    "message_count": 0,
                    "message_encoding": tm.get("serialization_format", "cdr"),
                    "schema_encoding": "",
                    "schema_text": "",
                    "qos_profiles": parse_qos_list(tm.get("offered_qos_profiles")),
                    "type_hash": tm.get("type_description_hash", ""),
                }
            else:  # a channel without them (rosbags writes no topic_type_hash into the channel)
                if not acc[name]["qos_profiles"]:
                    acc[name]["qos_profiles"] = parse_qos_list(t["topic_metadata"].get("offered_qos_profiles"))
                if not acc[name]["type_hash"]:
                    acc[name]["type_hash"] = t["topic_metadata"].get("type_description_hash", "") or ""
        return {name: TopicInfo(name=name, **v) for name, v in acc.items()}

    # ------------------------------------------------------------ summary
    @property
    def message_count(self) -> int:
        """Messages in the bag (all readable files)."""
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_time_ns(self) -> int | None:
        """Earliest log time [ns], None for an empty bag."""
        times = [f.start_ns for f in self._files if f.start_ns is not None]
        return min(times) if times else None

    @property
    def end_time_ns(self) -> int | None:
        """Latest log time [ns], None for an empty bag."""
        times = [f.end_ns for f in self._files if f.end_ns is not None]
        return max(times) if times else None

    @property
    def duration_ns(self) -> int:
        """``end_time_ns - start_time_ns`` [ns] (0 for an empty bag)."""
        s, e = self.start_time_ns, self.end_time_ns
        return 0 if s is None else e - s

    def message_class(self, type_name: str):
        """rclpy message class of a type recorded in the bag.

        Raises
        ------
        BagError
            If the type's Python package is not installed.
        """
        cls = self._classes.get(type_name)
        if cls is None:
            try:
                cls = msgdefs.get_message_class(type_name)
            except msgdefs.MessageDefinitionError as exc:
                raise BagError(f"bag {str(self.path)!r}: {exc}") from None
            self._classes[type_name] = cls
        return cls

    def select_topics(self, topics: Iterable[str] | str | None) -> list[str]:
        """Validate a topic selection.

        Parameters
        ----------
        topics : iterable of str, str or None
            Topic names; None = all topics of the bag.

        Returns
        -------
        list of str

        Raises
        ------
        BagError
            If a name is not a topic of the bag (the message lists the bag's topics).
        """
        if topics is None:
            return list(self.topics)
        if isinstance(topics, str):
            topics = [topics]
        topics = list(topics)
        unknown = [t for t in topics if t not in self.topics]
        if unknown:
            raise BagError(
                f"bag {str(self.path)!r}: unknown topic(s) {', '.join(unknown)} "
                f"(bag has {', '.join(sorted(self.topics)) or 'none'})"
            )
        return topics

    def messages(self, topics: Iterable[str] | str | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None, raw: bool = False) -> Iterator[BagMessage]:
        """Iterate messages in log-time order.

        Parameters
        ----------
        topics : iterable of str, optional
            Topics to read (default all). Unknown names raise :class:`BagError`.
        start_ns, end_ns : int, optional
            Keep ``start_ns <= log_time < end_ns`` [ns].
        raw : bool
            If True, do not deserialise (``BagMessage.message`` is None).

        Yields
        ------
        BagMessage
        """
        selected = self.select_topics(topics)
        if not raw:
            from rclpy.serialization import deserialize_message

            for t in selected:
                if self.topics[t].message_count:
                    self.message_class(self.topics[t].type_name)
        wanted = set(selected)
        streams = []
        for idx, f in enumerate(self._files):
            ids = {cid for cid, ch in f.channels.items() if ch.topic in wanted}
            if ids:
                pairs = f.iter_messages(ids, start_ns, end_ns)
                streams.append(((m.log_time, idx, n, ch, m) for n, (ch, m) in enumerate(pairs)))
        for _t, idx, _n, ch, m in heapq.merge(*streams, key=lambda x: (x[0], x[1], x[2])):
            schema = self._files[idx].schemas.get(ch.schema_id)
            type_name = schema.name if schema else self.topics[ch.topic].type_name
            data = bytes(m.data)
            obj = None
            if not raw:
                try:
                    obj = deserialize_message(data, self.message_class(type_name))
                except Exception as exc:  # noqa: BLE001 - rclpy raises plain exceptions
                    raise BagError(
                        f"bag {str(self.path)!r}: topic {ch.topic}: cannot deserialise {type_name} "
                        f"at log time {m.log_time} ns ({exc})"
                    ) from None
            yield BagMessage(ch.topic, type_name, m.log_time, m.publish_time, m.sequence, data, obj)

    def close(self) -> None:
        """Close the files (idempotent)."""
        for f in self._files:
            f.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def bag_info(path) -> dict:
    """Summary of a bag, like ``ros2 bag info``.

    Parameters
    ----------
    path : str or os.PathLike
        Bag folder or ``.mcap`` file.

    Returns
    -------
    dict
        ``{"path", "files", "message_count", "start_ns", "end_ns", "duration_ns", "truncated",
        "topics": {name: {"type", "count"}}}``.
    """
    with BagReader(path) as bag:
        return {
            "path": str(bag.path),
            "files": [str(p) for p in bag.files],
            "message_count": bag.message_count,
            "start_ns": bag.start_time_ns,
            "end_ns": bag.end_time_ns,
            "duration_ns": bag.duration_ns,
            "truncated": bag.truncated,
            "topics": {n: {"type": t.type_name, "count": t.message_count} for n, t in bag.topics.items()},
        }


__all__ = ["BagError", "BagMessage", "BagReader", "TopicInfo", "TruncatedBagWarning", "bag_info"]
