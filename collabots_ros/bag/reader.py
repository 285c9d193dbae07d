"""BagReader: messages, topics and statistics of an MCAP bag (ours or any rosbag2-style one).

Opens a bare .mcap, a rosbag2 bag directory (its .mcap files in metadata.yaml order) or a list of
files. A finalized file is read through its summary (chunk indexes, statistics) once its trailing magic
and summary CRC check out; chunk CRCs are checked as chunks are read (a damaged one raises BagError).
A file without a valid summary (cut off, killed hard, corrupt) raises BagError with what could still be
read, unless opened with recover=True: then the summary is not trusted and the file is salvaged
(collabots_ros.bag.check): every intact chunk wherever it lies, the complete messages of a chunk cut
off by the end, never a schema that does not parse. `collabots bag check` verifies a whole file.
No rclpy import.
"""
from __future__ import annotations

import heapq
import io
import mmap
import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE, read_magic

from collabots_ros.bag import BagError
from collabots_ros.bag import check as bag_check
from collabots_ros.bag.paths import bag_files
from collabots_ros.bag import qos as bag_qos

_RECORD_HEAD = 9  # opcode (1) + length (8)


@dataclass
class Topic:
    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list[dict[str, Any]]
    type_description_hash: str
    schema_encoding: str
    message_definition: str
    message_count: int = 0


class BagMessage(NamedTuple):  # a tuple: a frozen dataclass's __init__ cost a fifth of a plain read
    topic: str
    data: bytes
    log_time: int             # ns, receive time
    publish_time: int | None  # ns, send time (None: a plain read, see BagReader.messages)
    sequence: int | None = 0


@dataclass
class FileSummary:
    path: Path
    size: int
    profile: str = ""
    library: str = ""
    message_count: int = 0
    start: int = 0
    end: int = 0
    chunks: int = 0
    compression: set[str] = field(default_factory=set)
    recovered: bool = False
    damaged_chunks: int = 0
    partial_chunks: int = 0  # cut off by the end of the file; their complete messages are kept
    dropped: list[str] = field(default_factory=list)  # what recovery left out, and why
    problem: str = ""  # why the file needed recovery ("" if it is intact)
    channels: dict[int, Channel] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channel_counts: dict[int, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    _messages: list[Message] | None = None  # recovered messages (no index to seek by)


class BagReader:
    """Read a bag: `r = BagReader(path); r.topics; for m in r.messages(): ...`."""

    def __init__(self, path: str | os.PathLike | Iterable[str | os.PathLike], *, recover: bool = False):
        self.files = [self._open(f, recover) for f in bag_files(path)]
        self.topics: dict[str, Topic] = {}
        for fs in self.files:
            for cid, ch in fs.channels.items():
                topic = self.topics.get(ch.topic)
                if topic is None:
                    topic = self.topics[ch.topic] = self._topic(fs, ch)
                topic.message_count += fs.channel_counts.get(cid, 0)

    # -- summary -------------------------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def start_time(self) -> int:
        times = [f.start for f in self.files if f.message_count]
        return min(times) if times else 0

    @property
    def end_time(self) -> int:
        times = [f.end for f in self.files if f.message_count]
        return max(times) if times else 0

    @property
    def duration(self) -> int:
        return self.end_time - self.start_time

    @property
    def size(self) -> int:
        return sum(f.size for f in self.files)

    @property
    def compression(self) -> set[str]:
        return set().union(*(f.compression for f in self.files))

    @property
    def recovered(self) -> bool:
        return any(f.recovered for f in self.files)

    # -- messages ------------------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, start_time: int | None = None,
                 publish_times: bool = True) -> Iterator[BagMessage]:
        """Messages in log-time order (file order for equal times), optionally from start_time [ns] on.

        publish_times=False, the plain read (replay, render): once this reader has opened and checked the
        files, rosbags' reader reads them (it checks chunk CRCs as ours does; 2.4x mcap's reader alone on
        our files, docs/recording.md), and the messages carry log times only (publish_time and sequence
        None: rosbags does not hand them out). A recovered bag is read by ours either way."""
        wanted = None if topics is None else set(topics)
        plain = not publish_times and not self.recovered
        streams = [(self._rosbags_messages if plain else self._file_messages)(fs, wanted, start_time)
                   for fs in self.files]
        if len(streams) == 1:
            yield from streams[0]
            return
        yield from heapq.merge(*streams, key=lambda m: m.log_time)

    @staticmethod
    def _rosbags_messages(fs: FileSummary, wanted: set[str] | None, start_time: int | None
                          ) -> Iterator[BagMessage]:
        from rosbags.rosbag2 import Reader
        try:
            with Reader(fs.path) as reader:
                conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
                if not conns:
                    return
                for conn, t, data in reader.messages(connections=conns, start=start_time):
                    yield BagMessage(conn.topic, data, t, None, None)
        except Exception as exc:  # noqa: BLE001 - a damaged chunk, whatever the library raised
            raise BagError(f"{fs.path}: damaged chunk while reading messages ({_reason(exc)})") from None

    def _file_messages(self, fs: FileSummary, wanted: set[str] | None, start_time: int | None
                       ) -> Iterator[BagMessage]:
        if fs._messages is not None:  # recovered: already in memory, sort by log time (stable)
            for rec in sorted(fs._messages, key=lambda r: r.log_time):
                ch = fs.channels.get(rec.channel_id)
                if ch is None or (wanted is not None and ch.topic not in wanted):
                    continue
                if start_time is not None and rec.log_time < start_time:
                    continue
                yield BagMessage(ch.topic, rec.data, rec.log_time, rec.publish_time, rec.sequence)
            return
        names = None if wanted is None else [t for t in wanted if t in self.topics]
        if names == []:
            return
        with open(fs.path, "rb") as f:
            try:
                for _schema, ch, rec in SeekingReader(f, validate_crcs=True).iter_messages(
                        topics=names, starting_at=start_time, log_time_order=True):
                    yield BagMessage(ch.topic, rec.data, rec.log_time, rec.publish_time, rec.sequence)
            except Exception as exc:  # noqa: BLE001 - a damaged chunk, whatever the library raised
                raise BagError(f"{fs.path}: damaged chunk while reading messages ({_reason(exc)})") from None

    # -- opening -------------------------------------------------------------------------------------
    def _topic(self, fs: FileSummary, ch: Channel) -> Topic:
        sc = fs.schemas.get(ch.schema_id)
        try:
            profiles = bag_qos.parse_profiles(ch.metadata.get("offered_qos_profiles", ""))
        except ValueError:
            profiles = []  # unreadable QoS metadata: replay falls back to rosbag2's default offer
        return Topic(name=ch.topic, type=sc.name if sc else "", serialization_format=ch.message_encoding,
                     offered_qos_profiles=profiles,
                     type_description_hash=ch.metadata.get("topic_type_hash", ""),
                     schema_encoding=sc.encoding if sc else "",
                     message_definition=sc.data.decode(errors="replace") if sc else "")

    def _open(self, path: Path, recover: bool) -> FileSummary:
        fs = FileSummary(path=path, size=path.stat().st_size)
        try:
            self._read_summary(fs)
            if not recover:
                return fs
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - any failure to read the summary means: damaged file
            fs.problem = f"not finalized or damaged, no valid summary ({_reason(exc)})"
        # recovery never trusts a summary: a summary can be intact while chunks are overwritten
        scanned = scan(path)
        if not recover:
            raise BagError(f"{path}: {fs.problem or 'damaged'}; still readable with recovery: "
                           f"{scanned.message_count} messages in {scanned.chunks} complete chunks"
                           f"{_span(scanned)} on {len(scanned.channels)} topics")
        scanned.problem = fs.problem
        return scanned

    @staticmethod
    def _read_summary(fs: FileSummary) -> None:
        with open(fs.path, "rb") as f:
            try:
                read_magic(ReadDataStream(f))
            except Exception as exc:  # noqa: BLE001 - too short, wrong magic
                raise BagError(f"{fs.path}: not an MCAP file ({_reason(exc)})") from None
            _check_footer(f, fs.size)
            f.seek(0)
            reader = SeekingReader(f, validate_crcs=True)
            header = reader.get_header()
            fs.profile, fs.library = header.profile, header.library
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise McapError("no summary section (the writer did not finish)")
            st = summary.statistics
            fs.message_count, fs.start, fs.end = st.message_count, st.message_start_time, st.message_end_time
            fs.channel_counts = dict(st.channel_message_counts)
            fs.channels, fs.schemas = dict(summary.channels), dict(summary.schemas)
            fs.chunks = len(summary.chunk_indexes)
            fs.compression = {ci.compression or "none" for ci in summary.chunk_indexes}
            try:  # through the summary's metadata indexes
                for md in reader.iter_metadata():
                    fs.metadata[md.name] = md.metadata
            except Exception:  # noqa: BLE001 - metadata is optional; a damaged record ends the list
                pass


def _check_footer(f, size: int) -> None:
    """The trailing magic and the summary CRC (cheap: the summary only); McapError if either is wrong."""
    if size < 2 * MAGIC_SIZE + 29:
        raise McapError("too short for a finalized file")
    f.seek(size - MAGIC_SIZE - 29)
    tail = f.read(29 + MAGIC_SIZE)
    if tail[29:] != bag_check.MAGIC:
        raise McapError("the trailing magic is missing or damaged")
    if tail[0] != Opcode.FOOTER:
        raise McapError("no footer record before the trailing magic")
    summary_start, _, crc = struct.unpack_from("<QQI", tail, _RECORD_HEAD)
    if crc:
        start = summary_start or size - MAGIC_SIZE - 29
        if start > size - MAGIC_SIZE - 29:
            raise McapError("the footer points past itself")
        f.seek(start)
        if zlib.crc32(f.read(size - MAGIC_SIZE - 29 + _RECORD_HEAD + 16 - start)) != crc:
            raise McapError("summary CRC mismatch (the summary section was altered)")


def scan(path: Path) -> FileSummary:
    """Recovery: every intact chunk wherever it lies (collabots_ros.bag.check.find_chunks), the complete
    messages of a chunk cut off by the end of the file, and the records outside chunks up to the first
    damage. Damaged chunks are counted and skipped; a schema that does not parse is dropped with the
    messages of its channels (fs.dropped says which)."""
    fs = FileSummary(path=path, size=path.stat().st_size, recovered=True, _messages=[])
    with open(path, "rb") as f:
        if f.read(MAGIC_SIZE) != bag_check.MAGIC:
            fs.problem = "not an MCAP file (no MCAP magic at the start)"
            return fs
        if fs.size <= MAGIC_SIZE:
            return fs
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            outside = _scan_top_level(buf, fs) + _summary_records(buf, fs.size)
            for chunk in bag_check.find_chunks(buf, fs.size):
                if chunk.ok:
                    fs.chunks += 1
                elif chunk.partial:
                    fs.partial_chunks += 1
                else:
                    fs.damaged_chunks += 1
                    continue
                fs.compression.add(chunk.compression or "none")
                for rec in chunk.records:
                    _keep(rec, fs)
    for rec in outside:  # a chunk's records have its CRC behind them; those outside only fill gaps
        _keep(rec, fs)
    for sid, sc in list(fs.schemas.items()):
        why = bag_check.schema_problem(sc)
        if why:
            del fs.schemas[sid]
            fs.dropped.append(f"schema {sc.name!r} ({why})")
    usable = {cid for cid, ch in fs.channels.items() if ch.schema_id in fs.schemas or ch.schema_id == 0}
    lost = len(fs._messages)
    fs._messages = [m for m in fs._messages if m.channel_id in usable]
    lost -= len(fs._messages)
    if lost:
        fs.dropped.append(f"{lost} messages whose channel or schema is missing or damaged")
    fs.channels = {cid: ch for cid, ch in fs.channels.items() if cid in usable}
    msgs = fs._messages
    fs.message_count = len(msgs)
    if msgs:
        fs.start, fs.end = min(m.log_time for m in msgs), max(m.log_time for m in msgs)
    for m in msgs:
        fs.channel_counts[m.channel_id] = fs.channel_counts.get(m.channel_id, 0) + 1
    return fs


def _keep(rec, fs: FileSummary) -> None:
    if isinstance(rec, Schema):
        fs.schemas.setdefault(rec.id, rec)
    elif isinstance(rec, Channel):
        fs.channels.setdefault(rec.id, rec)
    elif isinstance(rec, Message):
        fs._messages.append(rec)


def _scan_top_level(buf, fs: FileSummary) -> list:
    """Header, metadata and messages outside chunks, and the schemas and channels outside chunks (the
    summary repeats them) returned to fill gaps; up to the first damage or the footer."""
    pos, outside = MAGIC_SIZE, []
    while pos + _RECORD_HEAD <= fs.size:
        opcode, length = buf[pos], int.from_bytes(buf[pos + 1:pos + _RECORD_HEAD], "little")
        end = pos + _RECORD_HEAD + length
        if not 0x01 <= opcode <= 0x0F or end > fs.size or opcode == Opcode.FOOTER:
            break
        if opcode != Opcode.CHUNK:
            stream = ReadDataStream(io.BytesIO(bytes(buf[pos + _RECORD_HEAD:end])))
            try:
                if opcode == Opcode.HEADER:
                    header = Header.read(stream)
                    fs.profile, fs.library = header.profile, header.library
                elif opcode == Opcode.SCHEMA:
                    outside.append(Schema.read(stream))
                elif opcode == Opcode.CHANNEL:
                    ch = Channel.read(stream)
                    if ch.topic.startswith("/") and ch.topic.isprintable():
                        outside.append(ch)
                elif opcode == Opcode.MESSAGE:
                    _keep(Message.read(stream, length), fs)
                elif opcode == Opcode.METADATA:
                    md = Metadata.read(stream)
                    fs.metadata[md.name] = md.metadata
            except Exception:  # noqa: BLE001 - a damaged record: we lost our place in the stream
                break
        pos = end
    return outside


def _summary_records(buf, size: int) -> list:
    """The schemas and channels of the summary section, found through the footer: the walk from the
    start may have stopped at damage before it. Empty if there is no footer or the summary is altered."""
    foot = size - MAGIC_SIZE - 29
    if foot <= MAGIC_SIZE or buf[foot] != Opcode.FOOTER:
        return []
    summary_start, _, crc = struct.unpack_from("<QQI", buf, foot + _RECORD_HEAD)
    if not MAGIC_SIZE <= summary_start < foot or (crc and zlib.crc32(buf[summary_start:foot + _RECORD_HEAD + 16]) != crc):
        return []
    out, pos = [], summary_start
    while pos + _RECORD_HEAD <= foot:
        opcode, length = buf[pos], int.from_bytes(buf[pos + 1:pos + _RECORD_HEAD], "little")
        end = pos + _RECORD_HEAD + length
        if end > foot:
            break
        stream = ReadDataStream(io.BytesIO(bytes(buf[pos + _RECORD_HEAD:end])))
        try:
            if opcode == Opcode.SCHEMA:
                out.append(Schema.read(stream))
            elif opcode == Opcode.CHANNEL:
                out.append(Channel.read(stream))
        except Exception:  # noqa: BLE001 - the CRC matched, so this is a writer's oddity: stop here
            break
        pos = end
    return out


def _reason(exc: BaseException) -> str:
    text = [line for line in str(exc).strip().splitlines() if line]
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _span(fs: FileSummary) -> str:
    return f" ({(fs.end - fs.start) / 1e9:.3f} s)" if fs.message_count else ""
