"""Rebuild a damaged bag: summary, chunk and message indexes and ``metadata.yaml`` from every
complete chunk (what ``ros2 bag reindex`` does for rosbag2; ``dct-mount-sim bag reindex BAG``).

A recorder that was killed (SIGKILL), or whose disk filled up, leaves an MCAP file without
summary, indexes and footer, and no ``metadata.yaml``: viewers and other readers (Foxglove,
rosbags) refuse it. :func:`reindex` walks each file record by record
(:func:`.mcap_scan.walk`), keeps every message of every complete chunk whose CRC is right,
and writes them, streamed, into a new file of the same name written by
:class:`.bag_writer.BagWriter` (indexed, with statistics and the ``rosbag2`` metadata record).
The original file is kept beside it as ``<name>.mcap.orig`` (``.orig.1``, ... if that exists),
an existing ``metadata.yaml`` as ``metadata.yaml.orig``.

Example::

    from dct_mount_sim.recording.reindex import reindex

    report = reindex("bags/start-20261217-030000")
    print(report.summary())
"""

from __future__ import annotations

import errno
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Channel, Message, Schema

from ..atomic import write_text_atomic
from . import mcap_scan
from .bag_writer import ROSBAG2_VERSION, BagWriter
from .errors import BagError
from .qos import parse_qos_list

ROS_DISTRO = "jazzy"
"""``ros_distro`` of a ``metadata.yaml`` written for a bag repaired in place."""


class _YamlDumper(yaml.SafeDumper):
    """SafeDumper writing ``~`` for null like yaml-cpp does."""


_YamlDumper.add_representer(
    type(None), lambda dumper, _v: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)


def dump_yaml(doc) -> str:
    """YAML text in block style, key order kept, ``~`` for null."""
    return yaml.dump(doc, Dumper=_YamlDumper, sort_keys=False, default_flow_style=False, allow_unicode=True)


@dataclass
class FileReport:
    """What was recovered from one MCAP file."""

    path: Path
    original: Path
    """Where the original file was kept."""
    size: int
    readable_bytes: int
    chunks: int
    damaged_chunks: list = field(default_factory=list)  # list[mcap_scan.ChunkReport]
    messages: int = 0
    topics: dict = field(default_factory=dict)  # topic -> message count
    start_ns: int | None = None
    end_ns: int | None = None
    was_finished: bool = False
    """The original had its footer and closing magic (nothing was missing but the rebuilt parts)."""
    in_place: bool = False
    """Repaired in place (cut after the last complete chunk, new summary appended), not copied."""
    dropped_for_room: int = 0
    """Complete chunks given up in place because the new summary did not fit behind them."""

    def line(self) -> str:
        span = (f", log time {self.start_ns / 1e9:.6f}..{self.end_ns / 1e9:.6f} s"
                if self.start_ns is not None else "")
        damaged = (f", {len(self.damaged_chunks)} damaged chunk(s) skipped "
                   f"({', '.join(str(c.number) for c in self.damaged_chunks)})" if self.damaged_chunks else "")
        tail = ("" if self.was_finished else
                f", {self.size - self.readable_bytes} byte(s) after the last complete record dropped")
        if self.dropped_for_room:
            tail += f", {self.dropped_for_room} last chunk(s) given up to make room for the summary"
        kept = (f"repaired in place, cut-off bytes kept in {self.original.name}" if self.in_place
                else f"original kept as {self.original.name}")
        return (f"{self.path.name}: recovered {self.messages} message(s) on {len(self.topics)} topic(s) "
                f"from {self.chunks - len(self.damaged_chunks)} complete chunk(s){span}{damaged}{tail}; {kept}")


@dataclass
class ReindexReport:
    """The result of :func:`reindex`."""

    bag: Path
    files: list = field(default_factory=list)  # list[FileReport]
    metadata_path: Path | None = None

    @property
    def messages(self) -> int:
        return sum(f.messages for f in self.files)

    def summary(self) -> str:
        lines = [f"reindexed {self.bag}: {self.messages} message(s) in {len(self.files)} file(s)"
                 + (f", {self.metadata_path.name} rebuilt" if self.metadata_path else "")]
        lines += ["  " + f.line() for f in self.files]
        return "\n".join(lines)


def _aside(path: Path) -> Path:
    target = path.with_name(path.name + ".orig")
    k = 1
    while target.exists():
        target = path.with_name(f"{path.name}.orig.{k}")
        k += 1
    return target


def _mcap_files(bag: Path) -> list[Path]:
    if bag.is_file():
        return [bag]
    if not bag.is_dir():
        raise BagError(f"bag {str(bag)!r}: no such file or folder")
    files = sorted(p for p in bag.glob("*.mcap") if p.is_file())
    if not files:
        raise BagError(f"bag {str(bag)!r}: no .mcap file in the folder")
    return files


def _rebuild_file(src: Path, work: Path) -> tuple[FileReport, dict, Path]:
    """Write the recoverable content of ``src`` to a new bag in the folder ``work``; returns the
    report, the new bag's metadata document and its MCAP file."""
    writer = BagWriter(work, close_at_exit=False)
    schemas: dict[int, Schema] = {}
    channels: dict[int, str] = {}
    scan = mcap_scan.ScanResult()
    report = FileReport(path=src, original=src, size=0, readable_bytes=0, chunks=0)
    try:
        with open(src, "rb") as f:
            try:
                for _off, rec in mcap_scan.walk(f, scan):
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        if rec.id in channels or rec.schema_id not in schemas:
                            continue
                        schema = schemas[rec.schema_id]
                        meta = rec.metadata or {}
                        writer.add_topic(rec.topic, schema.name, parse_qos_list(meta.get("offered_qos_profiles")),
                                         schema_text=schema.data.decode("utf-8", "replace"),
                                         type_hash=meta.get("topic_type_hash", ""))
                        channels[rec.id] = rec.topic
                    elif isinstance(rec, Message):
                        topic = channels.get(rec.channel_id)
                        if topic is None:
                            continue
                        writer.write(topic, rec.data, rec.log_time)
                        report.topics[topic] = report.topics.get(topic, 0) + 1
                        report.messages += 1
                        t = rec.log_time
                        report.start_ns = t if report.start_ns is None else min(report.start_ns, t)
                        report.end_ns = t if report.end_ns is None else max(report.end_ns, t)
            except ValueError as exc:  # not MCAP at all
                raise BagError(f"bag file {str(src)!r}: {exc}") from None
    finally:
        writer.close()
    report.size, report.readable_bytes = scan.size, scan.end_offset
    report.chunks = len(scan.chunks)
    report.damaged_chunks = [c for c in scan.chunks if c.error is not None]
    report.was_finished = not scan.cut
    return report, writer.metadata(), writer.mcap_path


@dataclass
class _Unit:
    """A readable chunk of the original and the message indexes written after it."""

    chunk: mcap_scan.ChunkReport
    counts: dict = field(default_factory=dict)  # channel id -> messages
    index_offsets: dict = field(default_factory=dict)  # channel id -> offset of its MessageIndex
    index_end: int = 0


def _repair_in_place(src: Path) -> tuple[FileReport, dict]:
    """Cut ``src`` after its last complete chunk (+ message indexes) and append a new summary and
    footer: no copy, for a disk that has no room for one. The cut-off bytes are kept in
    ``<name>.tail`` when they fit; returns the report and the rosbag2 metadata document."""
    from mcap.records import DataEnd, MessageIndex

    scan = mcap_scan.ScanResult()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    units: list[_Unit] = []
    cur: _Unit | None = None
    safe_end = None
    report = FileReport(path=src, original=src, size=0, readable_bytes=0, chunks=0, in_place=True)
    with open(src, "rb") as f:
        try:
            for off, rec in mcap_scan.walk(f, scan):
                if isinstance(rec, mcap_scan.ChunkReport):
                    cur = _Unit(rec) if rec.error is None else None
                    if cur is not None:
                        units.append(cur)
                    safe_end = None
                    continue
                inner = cur is not None and off == cur.chunk.offset
                if isinstance(rec, Schema):
                    schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel):
                    channels.setdefault(rec.id, rec)
                elif isinstance(rec, Message) and inner:
                    cur.counts[rec.channel_id] = cur.counts.get(rec.channel_id, 0) + 1
                elif isinstance(rec, MessageIndex) and cur is not None:
                    cur.index_offsets[rec.channel_id] = off
                    cur.index_end = scan.end_offset
                elif isinstance(rec, DataEnd):
                    safe_end = off  # a finished file: its old summary is replaced
                    break
                if not inner and not isinstance(rec, MessageIndex):
                    cur = None  # the writer moved on: the unit before is complete
                safe_end = scan.end_offset
        except ValueError as exc:
            raise BagError(f"bag file {str(src)!r}: {exc}") from None
    if cur is not None and units and units[-1] is cur and set(cur.index_offsets) != set(cur.counts):
        units.pop()  # cut inside the message indexes of the last chunk: drop that chunk
        safe_end = cur.chunk.offset
    if safe_end is None:
        safe_end = scan.end_offset
    size = scan.size
    tail = src.with_name(src.name + ".tail")
    if size > safe_end:
        try:
            with open(src, "rb") as f, open(tail, "wb") as t:
                f.seek(safe_end)
                shutil.copyfileobj(f, t)
            report.original = tail
        except OSError:
            tail.unlink(missing_ok=True)
            report.original = Path("(no room to keep the cut-off bytes)")
    else:
        report.original = Path("(nothing cut off)")
    while True:
        counts, starts, ends, data = _summary_bytes(units, channels, schemas, safe_end)
        try:
            with open(src, "r+b") as f:
                f.truncate(safe_end)
                f.seek(safe_end)
                f.write(data)
                f.flush()
            break
        except OSError as exc:
            if not units or exc.errno not in (errno.EFBIG, errno.ENOSPC):
                raise BagError(f"bag file {str(src)!r}: cannot write the new summary ({exc.strerror or exc})") from None
            # no room for the summary behind the last chunk: give that chunk up and try again
            safe_end = units.pop().chunk.offset
            report.dropped_for_room += 1
    report.size, report.readable_bytes = size, safe_end
    report.chunks = len(scan.chunks)
    report.damaged_chunks = [c for c in scan.chunks if c.error is not None]
    report.was_finished = not scan.cut
    report.messages = sum(counts.values())
    report.topics = {channels[c].topic: n for c, n in counts.items() if c in channels}
    if starts:
        report.start_ns, report.end_ns = min(starts), max(ends)
    return report, _metadata_for(src.name, channels, schemas, counts, report)


def _summary_bytes(units, channels, schemas, safe_end):
    """DataEnd, summary section, footer and closing magic for a file whose data ends at ``safe_end``."""
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import ChunkIndex, DataEnd, Footer, Statistics, SummaryOffset

    used = {cid for u in units for cid in u.counts}
    counts: dict[int, int] = {}
    for u in units:
        for cid, n in u.counts.items():
            counts[cid] = counts.get(cid, 0) + n
    starts = [u.chunk.start_ns for u in units if u.counts]
    ends = [u.chunk.end_ns for u in units if u.counts]
    b = RecordBuilder()
    DataEnd(0).write(b)
    summary_start = safe_end + b.count
    offsets = []

    def group(opcode, records):
        g0 = b.count
        for r in records:
            r.write(b)
        if b.count > g0:
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=safe_end + g0, group_length=b.count - g0))

    chan_list = [c for cid, c in sorted(channels.items()) if cid in used or c.schema_id in schemas]
    group(Opcode.SCHEMA, [schemas[k] for k in sorted(schemas)])
    group(Opcode.CHANNEL, chan_list)
    group(Opcode.STATISTICS, [Statistics(
        attachment_count=0, channel_count=len(chan_list), channel_message_counts=counts, chunk_count=len(units),
        message_count=sum(counts.values()), message_end_time=max(ends) if ends else 0,
        message_start_time=min(starts) if starts else 0, metadata_count=0, schema_count=len(schemas))])
    group(Opcode.CHUNK_INDEX, [ChunkIndex(
        chunk_length=u.chunk.record_length, chunk_start_offset=u.chunk.offset, compression=u.chunk.compression,
        compressed_size=u.chunk.compressed_size, message_end_time=u.chunk.end_ns,
        message_index_length=(u.index_end - min(u.index_offsets.values())) if u.index_offsets else 0,
        message_index_offsets=dict(u.index_offsets), message_start_time=u.chunk.start_ns,
        uncompressed_size=u.chunk.uncompressed_size) for u in units])
    summary_offset_start = safe_end + b.count
    for o in offsets:
        o.write(b)
    Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=0).write(b)
    return counts, starts, ends, b.end() + mcap_scan.MCAP_MAGIC


def _metadata_for(name, channels, schemas, counts, report) -> dict:
    start = report.start_ns or 0
    duration = (report.end_ns - report.start_ns) if report.start_ns is not None else 0
    topics = []
    for cid, ch in sorted(channels.items()):
        schema = schemas.get(ch.schema_id)
        meta = ch.metadata or {}
        topics.append({"topic_metadata": {
            "name": ch.topic, "type": schema.name if schema else "", "serialization_format": ch.message_encoding,
            "offered_qos_profiles": parse_qos_list(meta.get("offered_qos_profiles")),
            "type_description_hash": meta.get("topic_type_hash", "")}, "message_count": counts.get(cid, 0)})
    info = {"version": ROSBAG2_VERSION, "storage_identifier": "mcap", "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start}, "message_count": report.messages,
            "topics_with_message_count": topics, "compression_format": "", "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": report.messages}],
            "custom_data": None, "ros_distro": ROS_DISTRO}
    return {"rosbag2_bagfile_information": info}


def _room_for_copy(src: Path) -> bool:
    """The disk and the process's file-size limit allow a rewritten copy of ``src``."""
    import resource

    need = src.stat().st_size * 1.1 + (1 << 20)
    soft, _hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and soft < need:
        return False
    return shutil.disk_usage(src.parent).free > need


def reindex(path, mode: str = "auto") -> ReindexReport:
    """Rebuild the bag folder (or bare ``.mcap`` file) ``path`` from its complete chunks.

    Every ``.mcap`` file is rewritten from its readable, CRC-checked chunks, the original kept
    aside as ``<name>.orig``; a bag folder gets a new ``metadata.yaml`` (the old one, if any, kept
    as ``metadata.yaml.orig``).

    ``mode``: ``"copy"`` (as above), ``"in_place"`` (the file is cut after its last complete
    chunk and its message indexes, the cut-off bytes kept in ``<name>.tail``, and a new summary
    and footer appended: needs no room for a copy) or ``"auto"`` (the default: copy when the
    disk and the file-size limit leave room for it, else in place: what a full disk needs).

    Returns
    -------
    ReindexReport
        Per file: messages and topics recovered, log time span, damaged chunks skipped, bytes
        dropped after the last complete record.

    Raises
    ------
    BagError
        ``path`` is not a bag folder or MCAP file, or a file cannot be written (one line).
    """
    bag = Path(path)
    files = _mcap_files(bag)
    folder = bag if bag.is_dir() else bag.parent
    report = ReindexReport(bag=bag)
    infos = []
    work_root = folder / ".reindex-work"
    shutil.rmtree(work_root, ignore_errors=True)
    try:
        for k, src in enumerate(files):
            work = work_root / str(k) / "recovered"
            try:
                if mode == "copy" or (mode == "auto" and _room_for_copy(src)):
                    rep, doc, rebuilt = _rebuild_file(src, work)
                    rep.original = _aside(src)
                    src.rename(rep.original)
                    rebuilt.rename(src)
                else:
                    rep, doc = _repair_in_place(src)
            except OSError as exc:
                raise BagError(f"bag {str(bag)!r}: cannot write the rebuilt {src.name} "
                               f"({exc.strerror or exc})") from None
            report.files.append(rep)
            info = doc["rosbag2_bagfile_information"]
            info["relative_file_paths"] = [src.name]
            info["files"][0]["path"] = src.name
            infos.append(info)
    finally:
        shutil.rmtree(work_root, ignore_errors=True)
    if bag.is_dir():
        merged = _merge(infos)
        meta = folder / "metadata.yaml"
        try:
            if meta.exists():
                meta.rename(_aside(meta))
            write_text_atomic(meta, dump_yaml({"rosbag2_bagfile_information": merged}), fsync=True)
        except OSError as exc:
            raise BagError(f"bag {str(bag)!r}: cannot write metadata.yaml ({exc.strerror or exc})") from None
        report.metadata_path = meta
    return report


def _merge(infos: list[dict]) -> dict:
    """One rosbag2 metadata document for several rebuilt files (counts summed per topic)."""
    first = dict(infos[0])
    if len(infos) == 1:
        return first
    starts = [i["starting_time"]["nanoseconds_since_epoch"] for i in infos if i["message_count"]]
    ends = [i["starting_time"]["nanoseconds_since_epoch"] + i["duration"]["nanoseconds"]
            for i in infos if i["message_count"]]
    topics: dict[str, dict] = {}
    for i in infos:
        for t in i["topics_with_message_count"]:
            name = t["topic_metadata"]["name"]
            if name in topics:
                topics[name]["message_count"] += t["message_count"]
            else:
                topics[name] = {"topic_metadata": t["topic_metadata"], "message_count": t["message_count"]}
    first["relative_file_paths"] = [p for i in infos for p in i["relative_file_paths"]]
    first["files"] = [f for i in infos for f in i["files"]]
    first["message_count"] = sum(i["message_count"] for i in infos)
    first["topics_with_message_count"] = list(topics.values())
    first["starting_time"] = {"nanoseconds_since_epoch": min(starts) if starts else 0}
    first["duration"] = {"nanoseconds": (max(ends) - min(starts)) if starts else 0}
    return first
