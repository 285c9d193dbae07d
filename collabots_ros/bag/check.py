"""`collabots bag check FILE ...`: is an MCAP file intact, record by record? And the salvage of what is.

A file is healthy when: both magics are in place; every record from the header to the footer parses
and they tile the file exactly; every chunk decompresses to its declared size and matches its CRC; every
message index points at a message of its channel in the chunk before it; the data-section CRC (if
written) and the summary CRC in the footer match; the summary's chunk indexes name chunks that exist;
its statistics count the messages found; every schema parses as ros2msg. Anything else is listed.

The salvage (`salvage`, used by `BagReader(..., recover=True)` and `bag recover`) finds chunks by their
record signature wherever they are, so an overwritten chunk, index or length field loses only that chunk:
every intact chunk after it is kept. A chunk cut off by the end of the file gives every complete message
record its compressed prefix decodes to. A chunk that fails its CRC is dropped whole (its CRC covers the
whole chunk; nothing tells its good records from its bad ones). No rclpy import.
"""
from __future__ import annotations

import argparse
import io
import mmap
import re
import struct
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Message, MessageIndex, Metadata, Schema

from collabots_ros.bag import BagError
from collabots_ros.bag.schema import SCHEMA_ENCODING, check_schema_text

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # opcode (1) + record length (8)
_FOOTER = _HEAD + 20  # footer record: summary_start, summary_offset_start, summary_crc
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start, end, uncompressed size, crc, compression string length
_COMPRESSIONS = (b"", b"zstd", b"lz4")
_MAX_LISTED = 5  # problems of one kind listed by offset before they are only counted


@dataclass
class ChunkFound:
    offset: int
    end: int  # offset after the record (may lie past the end of a cut file)
    records: list = field(default_factory=list)  # parsed inner records (intact or partial prefix)
    compression: str = ""
    crc: bool = False  # the writer stored a CRC (0 means none: the chunk cannot be verified)
    ok: bool = False
    partial: bool = False  # cut off by the end of the file: records is the decodable prefix
    problem: str = ""
    message_offsets: dict[int, dict[int, int]] = field(default_factory=dict)  # channel -> {offset: log time}


@dataclass
class FileCheck:
    path: Path
    size: int
    problems: list[str] = field(default_factory=list)
    chunks: int = 0
    damaged_chunks: int = 0
    unverified_chunks: int = 0  # intact as far as they decode, but written without a CRC
    messages: int = 0  # messages in intact chunks (and outside chunks)
    summary_crc_checked: bool = False

    @property
    def healthy(self) -> bool:
        return not self.problems

    def add(self, kind: str, detail: str) -> None:
        same = [p for p in self.problems if p.startswith(kind)]
        if len(same) < _MAX_LISTED:
            self.problems.append(f"{kind} {detail}".rstrip())
        elif len(same) == _MAX_LISTED:
            self.problems.append(f"{kind} (and more)")

    def line(self) -> str:
        """One line for the user: every problem, then what is still readable."""
        chunks = f"{self.chunks} intact chunks" + (f", {self.damaged_chunks} damaged" if self.damaged_chunks else "")
        return f"{self.path}: damaged: {'; '.join(self.problems)} ({chunks}, {self.messages} messages readable)"


def _u64(buf, at: int) -> int:
    return struct.unpack_from("<Q", buf, at)[0]


def _decompress(compression: str, data: bytes, size: int, partial: bool) -> bytes:
    if compression == "zstd":
        if partial:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise ValueError(f"unsupported chunk compression {compression!r}")


def _inner_records(data: bytes, chunk: ChunkFound, complete: bool) -> None:
    """Parse the records of a chunk's uncompressed data; a partial chunk keeps its complete records."""
    pos = 0
    while pos + _HEAD <= len(data):
        opcode, length = data[pos], _u64(data, pos + 1)
        end = pos + _HEAD + length
        if end > len(data):
            if complete:
                raise ValueError(f"a record inside the chunk runs past its end (offset {pos})")
            return
        body = data[pos + _HEAD:end]
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.SCHEMA:
            chunk.records.append(Schema.read(stream))
        elif opcode == Opcode.CHANNEL:
            chunk.records.append(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            msg = Message.read(stream, length)
            chunk.records.append(msg)
            chunk.message_offsets.setdefault(msg.channel_id, {})[pos] = msg.log_time
        elif complete:
            raise ValueError(f"unexpected record (opcode 0x{opcode:02x}) inside a chunk")
        pos = end
    if complete and pos != len(data):
        raise ValueError("trailing bytes inside the chunk")


def read_chunk(buf, offset: int, size: int) -> ChunkFound | None:
    """The chunk record at offset, checked; None if no chunk record starts there."""
    if offset + _HEAD + _CHUNK_FIXED > size or buf[offset] != Opcode.CHUNK:
        return None
    length = _u64(buf, offset + 1)
    at = offset + _HEAD
    start, end_t, usize = struct.unpack_from("<QQQ", buf, at)
    crc, clen = struct.unpack_from("<II", buf, at + 24)
    if clen > 4 or bytes(buf[at + 32:at + 32 + clen]) not in _COMPRESSIONS or start > end_t:
        return None
    rec_at = at + 32 + clen
    if rec_at + 8 > size:
        return None
    rlen = _u64(buf, rec_at)
    if length != _CHUNK_FIXED + clen + 8 + rlen:
        return None  # not a chunk: the lengths of a real one agree
    chunk = ChunkFound(offset, offset + _HEAD + length, crc=bool(crc))
    compression = chunk.compression = bytes(buf[at + 32:at + 32 + clen]).decode()
    partial = chunk.end > size
    data = bytes(buf[rec_at + 8:min(chunk.end, size)])
    try:
        raw = _decompress(compression, data, usize, partial)
        if not partial:
            if len(raw) != usize:
                raise ValueError(f"decompresses to {len(raw)} bytes, not the declared {usize}")
            if crc and zlib.crc32(raw) != crc:
                raise ValueError("CRC mismatch")
        _inner_records(raw, chunk, complete=not partial)
    except Exception as exc:  # noqa: BLE001 - any decoding failure means: this chunk is damaged
        chunk.problem = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")
        chunk.records, chunk.message_offsets = [], {}
        if partial:
            chunk.partial = True  # the cut chunk gave nothing we could decode
        return chunk
    chunk.ok, chunk.partial = not partial, partial
    return chunk


_CHUNK_SIGNATURE = re.compile(rb"\x06", re.DOTALL)


def find_chunks(buf, size: int, start: int = len(MAGIC)) -> list[ChunkFound]:
    """Every chunk record in buf from start, found by its signature; intact ones first claim their bytes."""
    found: list[ChunkFound] = []
    claimed_until = 0
    for m in _CHUNK_SIGNATURE.finditer(buf, start):
        off = m.start()
        if off < claimed_until:
            continue
        chunk = read_chunk(buf, off, size)
        if chunk is None:
            continue
        found.append(chunk)
        if chunk.ok or chunk.partial:
            claimed_until = chunk.end
    return found


def schema_problem(sc: Schema) -> str | None:
    if sc.encoding != SCHEMA_ENCODING:
        return None  # not ours to parse (ros2idl, protobuf, ...): kept as it is
    return check_schema_text(sc.name, sc.data)


def check_file(path: str | Path) -> FileCheck:
    """Check one .mcap file completely (reads it once, memory-mapped)."""
    path = Path(path)
    if not path.is_file():
        raise BagError(f"{path}: no such file")
    with open(path, "rb") as fh:
        size = path.stat().st_size
        if size < len(MAGIC) or fh.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (no MCAP magic at the start)")
        if size <= len(MAGIC):
            fc = FileCheck(path, size)
            fc.add("no records:", "the file ends after its magic")
            return fc
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            return _check(path, buf, size)


def _check(path: Path, buf, size: int) -> FileCheck:
    fc = FileCheck(path, size)
    if bytes(buf[size - len(MAGIC):]) != MAGIC:
        fc.add("trailing magic missing or damaged", "")
    pos, last_chunk, footer_at, data_end_seen = len(MAGIC), None, None, False
    chunk_offsets: set[int] = set()
    indexed: list[int] = []
    stats_count: int | None = None
    lost_at: int | None = None
    while pos < size:
        if pos + _HEAD > size:
            fc.add("cut off:", f"{size - pos} stray bytes at offset {pos}")
            break
        opcode, length = buf[pos], _u64(buf, pos + 1)
        end = pos + _HEAD + length
        if not 0x01 <= opcode <= 0x0F:
            fc.add("unreadable record", f"at offset {pos} (opcode 0x{opcode:02x})")
            lost_at = pos
            break
        if end > size:
            if opcode == Opcode.CHUNK:
                chunk = read_chunk(buf, pos, size)
                if chunk is not None and chunk.partial:
                    fc.messages += sum(isinstance(r, Message) for r in chunk.records)
            fc.add("cut off:", f"a record at offset {pos} runs past the end of the file")
            lost_at = pos
            break
        if opcode == Opcode.CHUNK:
            chunk = read_chunk(buf, pos, size)
            if chunk is None:
                fc.add("unreadable chunk", f"at offset {pos} (its length fields disagree)")
                lost_at = pos
                break
            chunk_offsets.add(pos)
            if chunk.ok:
                fc.chunks += 1
                fc.unverified_chunks += not chunk.crc
                fc.messages += sum(isinstance(r, Message) for r in chunk.records)
                for r in chunk.records:
                    if isinstance(r, Schema) and (why := schema_problem(r)):
                        fc.add("schema", f"{r.name!r} in the chunk at offset {pos}: {why}")
            else:
                fc.damaged_chunks += 1
                fc.add("damaged chunk", f"at offset {pos} ({chunk.problem})")
            last_chunk = chunk
        else:
            body = bytes(buf[pos + _HEAD:end])
            try:
                _check_record(fc, opcode, body, pos, last_chunk, buf)
            except Exception as exc:  # noqa: BLE001 - a record that does not parse is damage
                fc.add("unreadable record", f"at offset {pos} ({type(exc).__name__})")
            if opcode == Opcode.DATA_END:
                data_end_seen = True
            elif opcode == Opcode.CHUNK_INDEX and length >= 8:
                indexed.append(_u64(body, 16))  # message start, end, chunk start offset
            elif opcode == Opcode.STATISTICS and length >= 8:
                stats_count = _u64(body, 0)
            elif opcode == Opcode.FOOTER:
                footer_at = pos
                pos = end
                break
        pos = end
    if lost_at is not None:
        # resynchronise on the chunks after the damage: what recovery would still find
        for chunk in find_chunks(buf, size, lost_at + 1):
            if chunk.ok:
                fc.chunks += 1
                fc.messages += sum(isinstance(r, Message) for r in chunk.records)
            elif not chunk.partial:
                fc.damaged_chunks += 1
            else:
                fc.messages += sum(isinstance(r, Message) for r in chunk.records)
        return fc
    if footer_at is None:
        fc.add("no footer:", "the file was not finalized (cut off or the writer was killed)")
    elif pos != size - len(MAGIC):
        fc.add("footer", f"at offset {footer_at} is not followed by the trailing magic")
    if not data_end_seen and footer_at is not None:
        fc.add("no data-end record", "")
    missing = [o for o in indexed if o not in chunk_offsets]
    if missing:
        fc.add("chunk index", f"names chunks at offsets {missing[:_MAX_LISTED]} that are not there")
    if stats_count is not None and not fc.damaged_chunks and stats_count != fc.messages:
        fc.add("statistics", f"count {stats_count} messages, the chunks hold {fc.messages}")
    return fc


def _check_record(fc: FileCheck, opcode: int, body: bytes, pos: int, last_chunk: ChunkFound | None, buf) -> None:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.HEADER:
        Header.read(stream)
    elif opcode == Opcode.SCHEMA:
        sc = Schema.read(stream)
        if why := schema_problem(sc):
            fc.add("schema", f"{sc.name!r} at offset {pos}: {why}")
    elif opcode == Opcode.CHANNEL:
        Channel.read(stream)
    elif opcode == Opcode.MESSAGE:
        Message.read(stream, len(body))
        fc.messages += 1
    elif opcode == Opcode.MESSAGE_INDEX:
        mi = MessageIndex.read(stream)
        offsets = last_chunk.message_offsets.get(mi.channel_id, {}) if last_chunk and last_chunk.ok else None
        if offsets is not None and any(offsets.get(off) != t for t, off in mi.records):
            fc.add("message index", f"at offset {pos} points at no message of channel {mi.channel_id}")
    elif opcode == Opcode.METADATA:
        Metadata.read(stream)
    elif opcode == Opcode.DATA_END:
        crc = struct.unpack_from("<I", body, 0)[0]
        if crc and zlib.crc32(buf[:pos]) != crc:
            fc.add("data section CRC", "mismatch")
    elif opcode == Opcode.FOOTER:
        summary_start, _offsets, crc = struct.unpack_from("<QQI", body, 0)
        if crc:
            fc.summary_crc_checked = True
            start = summary_start or pos
            if zlib.crc32(buf[start:pos + _HEAD + 16]) != crc:
                fc.add("summary CRC", "mismatch (the summary section was altered)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="collabots bag check",
        description="Check MCAP files record by record (CRCs, indexes, summary). Exit 0 if every file is "
                    "intact, 1 if one is damaged, 2 if one cannot be checked (missing, not MCAP).")
    parser.add_argument("bag", nargs="+", help=".mcap files or rosbag2 bag directories")
    args = parser.parse_args(argv)
    from collabots_ros.bag.paths import bag_files
    rc = 0
    for arg in args.bag:
        try:
            for f in bag_files(arg):
                fc = check_file(f)
                if fc.healthy:
                    print(f"{f}: intact ({fc.chunks} chunks, {fc.messages} messages, chunk CRCs"
                          f"{' and summary CRC' if fc.summary_crc_checked else ''} verified"
                          f"{f'; {fc.unverified_chunks} chunks have no CRC' if fc.unverified_chunks else ''})")
                else:
                    print(f"bag check: {fc.line()}", file=sys.stderr)
                    rc = max(rc, 1)
        except BagError as exc:
            print(f"bag check: {exc}", file=sys.stderr)
            rc = 2
        except Exception as exc:  # noqa: BLE001 - a user gets one line, never a traceback
            print(f"bag check: {arg}: unreadable ({type(exc).__name__}: {exc})", file=sys.stderr)
            rc = 2
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
