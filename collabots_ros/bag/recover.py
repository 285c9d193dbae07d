"""`collabots bag recover DAMAGED OUT.mcap`: rewrite every message of a damaged file's complete chunks
into a new, finalized bag (summary, indexes, statistics), keeping schemas and channel metadata."""
from __future__ import annotations

import argparse
import sys

from collabots_ros.bag.qos import parse_profiles
from collabots_ros.bag.reader import BagError, BagReader
from collabots_ros.bag.writer import BagWriter


def recover(src: str, dst: str, compression: str = "zstd") -> tuple[int, int]:
    """Copy what is readable from src into dst; returns (messages, topics)."""
    reader = BagReader(src, recover=True)
    with BagWriter(dst, compression=compression) as writer:
        for fs in reader.files:
            for ch in fs.channels.values():
                sc = fs.schemas.get(ch.schema_id)
                if sc is None or ch.topic in writer.topics:
                    continue
                writer.add_topic(ch.topic, sc.name, parse_profiles(ch.metadata.get("offered_qos_profiles", "")),
                                 message_definition=sc.data.decode(), type_hash=ch.metadata.get("topic_type_hash", ""),
                                 serialization_format=ch.message_encoding, schema_encoding=sc.encoding)
        for m in reader.messages(topics=list(writer.topics)):
            writer.write(m.topic, m.data, m.log_time, m.publish_time, m.sequence)
        return writer.message_count, len(writer.topics)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="collabots bag recover",
                                     description="Rewrite the complete chunks of a damaged bag into a new file.")
    parser.add_argument("bag", help="damaged .mcap file (or bag directory)")
    parser.add_argument("output", help="new .mcap file or bag directory")
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    args = parser.parse_args(argv)
    try:
        n, topics = recover(args.bag, args.output, args.compression)
    except (BagError, ValueError, OSError) as exc:
        print(f"bag recover: {exc}", file=sys.stderr)
        return 1
    print(f"recovered {n} messages on {topics} topics into {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
