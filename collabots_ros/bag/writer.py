"""BagWriter: serialized messages into MCAP files laid out exactly as rosbag2's MCAP storage writes them.

Header profile `ros2`; one schema per type (ros2msg, see schema.py); one channel per topic with metadata
`offered_qos_profiles` and `topic_type_hash`; `cdr` messages with log time (receive) and publish time
(send); chunked, zstd/lz4 compressed, message indexes, summary with statistics; a `rosbag2` metadata
record holding the bag metadata (version 9) so `ros2 bag info` reads the QoS names correctly.
A path ending in .mcap is one bare file; any other path is a rosbag2 bag directory (<dir>/<dir>_<i>.mcap
plus metadata.yaml), which is the only layout that can be split. No rclpy import.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Iterable

import mcap
import yaml
from mcap.writer import CompressionType, Writer

from collabots_ros import atomic
from collabots_ros.bag import BagError
from collabots_ros.bag import qos as bag_qos
from collabots_ros.bag import schema as bag_schema

BAG_VERSION = 9  # rosbag2 metadata version (Jazzy/Kilted): QoS policies as names
PROFILE = "ros2"
LIBRARY = f"collabots_ros 0.1.0; mcap {mcap.__version__}"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
DEFAULT_CHUNK_SIZE = 768 * 1024  # the MCAP C++ writer's default, used by rosbag2


@dataclass
class TopicSpec:
    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]]
    type_description_hash: str
    message_definition: str
    serialization_format: str = bag_schema.MESSAGE_ENCODING
    schema_encoding: str = bag_schema.SCHEMA_ENCODING


@dataclass
class FileStats:
    path: Path
    start: int = 0  # ns, first log time
    end: int = 0    # ns, last log time
    count: int = 0
    topic_counts: dict[str, int] = field(default_factory=dict)


class BagWriter:
    """Write one bag; `with BagWriter(path) as w: w.add_topic(...); w.write(...)`."""

    def __init__(self, path: str | os.PathLike, *, compression: str = "zstd",
                 chunk_size: int = DEFAULT_CHUNK_SIZE, split_size: int = 0, split_duration: float = 0.0,
                 ros_distro: str | None = None):
        if compression not in COMPRESSIONS:
            raise BagError(f"compression must be one of {sorted(COMPRESSIONS)} (got {compression!r})")
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be > 0 bytes (got {chunk_size})")
        if split_size < 0 or split_duration < 0:
            raise BagError("split_size and split_duration must be >= 0 (0 = no split)")
        self.path = Path(path)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.split_size = int(split_size)
        self.split_duration_ns = int(split_duration * 1e9)
        self.ros_distro = ros_distro or os.environ.get("ROS_DISTRO", "kilted")
        self.single_file = self.path.suffix == ".mcap"
        if self.single_file and (self.split_size or self.split_duration_ns):
            raise BagError(f"output {self.path}: splitting needs a bag directory, not a .mcap file path")
        if self.single_file:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise BagError(f"output directory {self.path} already exists and is not empty")
            self.path.mkdir(parents=True, exist_ok=True)
        self.topics: dict[str, TopicSpec] = {}
        self.files: list[FileStats] = []
        self.topic_counts: dict[str, int] = {}
        self.message_count = 0
        self._start: int | None = None
        self._end = 0
        self._stream: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._pending = 0  # bytes added to the open chunk since the file position last moved
        self._last_tell = 0
        self._closed = False
        self._open_file()

    # -- topics and messages ---------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Iterable[dict[str, Any]] = (), *,
                  message_definition: str | None = None, type_hash: str | None = None,
                  serialization_format: str = bag_schema.MESSAGE_ENCODING,
                  schema_encoding: str = bag_schema.SCHEMA_ENCODING) -> TopicSpec:
        """Declare a topic (once); the schema text and hash default to the installed type's."""
        if name in self.topics:
            return self.topics[name]
        if not name.startswith("/"):
            raise BagError(f"topic name {name!r} must be absolute (start with '/')")
        bag_schema.TypeName.parse(type_name)
        if message_definition is None:  # one schema per type in the file: build its text once
            message_definition = next((t.message_definition for t in self.topics.values() if t.type == type_name),
                                      None)
        spec = TopicSpec(
            name=name, type=type_name, offered_qos_profiles=list(offered_qos_profiles),
            type_description_hash=bag_schema.type_hash(type_name) if type_hash is None else type_hash,
            message_definition=(bag_schema.message_definition(type_name) if message_definition is None
                                else message_definition),
            serialization_format=serialization_format, schema_encoding=schema_encoding)
        self.topics[name] = spec
        self.topic_counts.setdefault(name, 0)
        self._register(spec)
        return spec

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialized message; log_time = receive time [ns], publish_time = send time [ns]."""
        if self._closed:
            raise BagError("BagWriter is closed")
        if topic not in self._channel_ids:
            raise BagError(f"topic {topic!r} was not added (call add_topic first)")
        log_time = int(log_time)
        if (self.split_size or self.split_duration_ns) and self._should_split(log_time):
            self._split()
        assert self._writer is not None
        self._writer.add_message(self._channel_ids[topic], log_time=log_time, data=data,
                                 publish_time=log_time if publish_time is None else int(publish_time),
                                 sequence=int(sequence) & 0xFFFFFFFF)
        self._pending += len(data) + 31  # opcode, length, channel, sequence, two times, payload
        # the bag metadata's counts and times, per file and in all (mcap's Writer keeps its own private)
        stats = self.files[-1]
        if stats.count == 0 or log_time < stats.start:
            stats.start = log_time
        if log_time > stats.end:
            stats.end = log_time
        stats.count += 1
        stats.topic_counts[topic] = stats.topic_counts.get(topic, 0) + 1
        if self._start is None or log_time < self._start:
            self._start = log_time
        if log_time > self._end:
            self._end = log_time
        self.message_count += 1
        self.topic_counts[topic] += 1

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS, so a hard kill loses at most what came after."""
        if self._writer is not None and not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Finish the file (summary, statistics, indexes) and write metadata.yaml for a bag directory."""
        if self._closed:
            return
        self._finish_file()
        self._closed = True
        if not self.single_file:
            text = yaml.safe_dump({"rosbag2_bagfile_information": self.metadata()}, sort_keys=False,
                                  default_flow_style=False)
            atomic.write_text(self.path / "metadata.yaml", text)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- rosbag2 bag metadata --------------------------------------------------------------------------
    def metadata(self) -> dict[str, Any]:
        """The BagMetadata mapping rosbag2 writes (metadata.yaml and the `rosbag2` MCAP record)."""
        start = self._start or 0
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": max(0, self._end - start)},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type,
                                    "serialization_format": t.serialization_format,
                                    "offered_qos_profiles": t.offered_qos_profiles,
                                    "type_description_hash": t.type_description_hash},
                 "message_count": self.topic_counts[t.name]}
                for t in self.topics.values()],
            "compression_format": "",  # chunk compression is the storage's, not rosbag2_compression's
            "compression_mode": "",
            "relative_file_paths": [f.path.name for f in self.files],
            "files": [{"path": f.path.name, "starting_time": {"nanoseconds_since_epoch": f.start},
                       "duration": {"nanoseconds": max(0, f.end - f.start)}, "message_count": f.count}
                      for f in self.files],
            "custom_data": None,
            "ros_distro": self.ros_distro,
        }

    # -- files -----------------------------------------------------------------------------------------
    def _file_path(self, index: int) -> Path:
        return self.path if self.single_file else self.path / f"{self.path.name}_{index}.mcap"

    def _open_file(self) -> None:
        path = self._file_path(len(self.files))
        self._stream = open(path, "wb")
        self._writer = Writer(self._stream, chunk_size=self.chunk_size,
                              compression=COMPRESSIONS[self.compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schema_ids, self._channel_ids = {}, {}
        self._pending, self._last_tell = 0, self._stream.tell()
        self.files.append(FileStats(path))
        for spec in self.topics.values():  # every split file names every topic, like rosbag2
            self._register(spec)

    def _register(self, spec: TopicSpec) -> None:
        assert self._writer is not None
        if spec.type not in self._schema_ids:
            self._schema_ids[spec.type] = self._writer.register_schema(
                name=spec.type, encoding=spec.schema_encoding, data=spec.message_definition.encode())
        self._channel_ids[spec.name] = self._writer.register_channel(
            topic=spec.name, message_encoding=spec.serialization_format,
            schema_id=self._schema_ids[spec.type],
            metadata={"offered_qos_profiles": bag_qos.dump_profiles(spec.offered_qos_profiles),
                      "topic_type_hash": spec.type_description_hash})

    def _finish_file(self) -> None:
        assert self._writer is not None and self._stream is not None
        meta = self.metadata()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
            meta, sort_keys=False, default_flow_style=False)})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._writer, self._stream = None, None

    def _size_estimate(self) -> int:
        assert self._stream is not None
        tell = self._stream.tell()
        if tell != self._last_tell:  # a chunk went out: the open chunk restarted
            self._last_tell, self._pending = tell, 0
        return tell + self._pending

    def _should_split(self, log_time: int) -> bool:
        stats = self.files[-1]
        if stats.count == 0:
            return False
        if self.split_duration_ns and log_time - stats.start >= self.split_duration_ns:
            return True
        return bool(self.split_size) and self._size_estimate() >= self.split_size

    def _split(self) -> None:
        self._finish_file()
        self._open_file()
