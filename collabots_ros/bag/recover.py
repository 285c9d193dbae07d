"""`collabots bag recover DAMAGED OUT`: salvage a damaged or cut-off bag into a new, finalized one.

Every intact chunk is kept wherever it lies (an overwritten chunk loses only itself), a chunk cut off by
the end of the file gives its complete messages, and a schema that does not parse is never copied (the
messages of its channels are left out and said so). The output has a summary, indexes and statistics,
and keeps schemas and channel metadata. Exit 0: something was recovered; 1: nothing readable was left;
2: the input cannot be used at all (missing, not MCAP) or OUT cannot be written.
"""
from __future__ import annotations

import argparse
import sys

from collabots_ros.bag import BagError, error_line
from collabots_ros.bag.qos import parse_profiles
from collabots_ros.bag.reader import BagReader
from collabots_ros.bag.writer import BagWriter


def recover(src: str, dst: str, compression: str = "zstd") -> tuple[int, int, BagReader]:
    """Copy what is readable from src into dst; returns (messages, topics, the salvaging reader)."""
    reader = BagReader(src, recover=True)
    for fs in reader.files:
        if fs.problem.startswith("not an MCAP file"):
            raise BagError(f"{fs.path}: {fs.problem}")
    with BagWriter(dst, compression=compression) as writer:
        for fs in reader.files:
            for ch in fs.channels.values():
                sc = fs.schemas.get(ch.schema_id)
                if sc is None or ch.topic in writer.topics:
                    continue
                try:
                    profiles = parse_profiles(ch.metadata.get("offered_qos_profiles", ""))
                except BagError:
                    profiles = []  # unreadable QoS metadata: the channel is still worth keeping
                writer.add_topic(ch.topic, sc.name, profiles, message_definition=sc.data.decode(),
                                 type_hash=ch.metadata.get("topic_type_hash", ""),
                                 serialization_format=ch.message_encoding, schema_encoding=sc.encoding)
        for m in reader.messages(topics=list(writer.topics)):
            writer.write(m.topic, m.data, m.log_time, m.publish_time, m.sequence)
        return writer.message_count, len(writer.topics), reader


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="collabots bag recover",
                                     description="Salvage the intact chunks of a damaged bag into a new file.")
    parser.add_argument("bag", help="damaged .mcap file (or bag directory)")
    parser.add_argument("output", help="new .mcap file or bag directory")
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    args = parser.parse_args(argv)
    try:
        n, topics, reader = recover(args.bag, args.output, args.compression)
    except Exception as exc:  # noqa: BLE001 - a user gets one line, never a traceback
        print(error_line("bag recover", args.bag, exc), file=sys.stderr)
        return 2
    files = reader.files
    skipped = sum(f.damaged_chunks for f in files)
    partial = sum(f.partial_chunks for f in files)
    dropped = [f"{f.path.name}: {d}" for f in files for d in f.dropped]
    print(f"recovered {n} messages on {topics} topics into {args.output} from {sum(f.chunks for f in files)} "
          f"intact chunks" + (f" and {partial} cut-off chunk" if partial else "")
          + (f"; {skipped} damaged chunks skipped" if skipped else "")
          + (f"; left out: {'; '.join(dropped)}" if dropped else ""))
    if n == 0:
        print(f"bag recover: {args.bag}: no readable messages", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
