"""`collabots bag info FILE`: what `ros2 bag info` prints, for our MCAP bags and anyone's.

Every file is checked first, record by record (collabots_ros.bag.check: chunk CRCs, message indexes,
summary CRC, trailing magic), and the output says so ("Integrity:"); `--no-check` skips that and says
it did. A damaged file is one line on stderr saying what is wrong and what can still be read (exit 1);
`--recover` prints the information of the salvaged part instead (exit 0). A file that is missing or
not MCAP at all: one line, exit 2. Never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone

from collabots_ros.bag import BagError, error_line
from collabots_ros.bag.check import FileCheck, check_file
from collabots_ros.bag.paths import bag_files
from collabots_ros.bag.reader import BagReader

INDENT = " " * 19  # ros2 bag info aligns values at column 19


def human_size(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    return f"{n} B"


def stamp(ns: int) -> str:
    """'Dec 12 2026 10:15:59.151234567 (1797070559.151234567)', UTC, like ros2 bag info."""
    sec, nsec = divmod(ns, 1_000_000_000)
    when = datetime.fromtimestamp(sec, tz=timezone.utc).strftime("%b %d %Y %H:%M:%S")
    return f"{when}.{nsec:09d} ({sec}.{nsec:09d})"


def format_info(reader: BagReader, checks: list[FileCheck] | None = None) -> str:
    files = [f.path.name for f in reader.files]
    distro = next((md.get("serialized_metadata", "") for f in reader.files
                   for name, md in f.metadata.items() if name == "rosbag2"), "")
    ros_distro = ""
    for line in distro.splitlines():
        if line.startswith("ros_distro:"):
            ros_distro = line.split(":", 1)[1].strip()
    topics = sorted(reader.topics.values(), key=lambda t: t.name)
    types: dict[str, list[int]] = {}
    for t in topics:
        entry = types.setdefault(t.type, [0, 0])
        entry[0] += t.message_count
        entry[1] += 1
    compression = ", ".join(sorted(reader.compression)) or "none (no chunks)"
    lines = [
        "",
        f"{'Files:':<19}{files[0]}",
        *[f"{INDENT}{name}" for name in files[1:]],
        f"{'Bag size:':<19}{human_size(reader.size)}",
        f"{'Storage id:':<19}mcap",
        f"{'ROS Distro:':<19}{ros_distro or 'unknown'}",
        f"{'Compression:':<19}{compression}",
        f"{'Duration:':<19}{reader.duration / 1e9:.9f}s",
        f"{'Start:':<19}{stamp(reader.start_time) if reader.message_count else 'n/a'}",
        f"{'End:':<19}{stamp(reader.end_time) if reader.message_count else 'n/a'}",
        f"{'Messages:':<19}{reader.message_count}",
    ]
    if checks is None:
        lines.append(f"{'Integrity:':<19}not checked (--no-check)")
    elif all(c.healthy for c in checks):
        unverified = sum(c.unverified_chunks for c in checks)
        lines.append(f"{'Integrity:':<19}checked: {sum(c.chunks for c in checks)} chunks intact, chunk CRCs"
                     f"{', summary CRC' if all(c.summary_crc_checked for c in checks) else ''} and indexes verified"
                     + (f" ({unverified} chunks written without a CRC: decoded, not verified)" if unverified else ""))
    else:
        lines.append(f"{'Integrity:':<19}damaged: " + "; ".join(f"{c.path.name}: {'; '.join(c.problems)}"
                                                              for c in checks if not c.healthy))
    if reader.recovered:
        damaged = sum(f.damaged_chunks for f in reader.files)
        partial = sum(f.partial_chunks for f in reader.files)
        lines.append(f"{'Recovered:':<19}{sum(f.chunks for f in reader.files)} complete chunks"
                     + (f", {partial} cut-off chunk" if partial else "")
                     + (f", {damaged} damaged chunks skipped" if damaged else ""))
        for f in reader.files:
            lines.extend(f"{INDENT}left out: {f.path.name}: {d}" for d in f.dropped)
    label = "Topic information: "
    for i, t in enumerate(topics):
        lines.append(f"{label if i == 0 else ' ' * len(label)}Topic: {t.name} | Type: {t.type} | "
                     f"Count: {t.message_count} | Serialization Format: {t.serialization_format}")
    if not topics:
        lines.append(label)
    label = "Type information:  "
    for i, (name, (count, n_topics)) in enumerate(sorted(types.items())):
        lines.append(f"{label if i == 0 else ' ' * len(label)}Type: {name} | Count: {count} | "
                     f"Topics: {n_topics}")
    lines.append(f"{'Services:':<19}0")
    lines.append("Service information: ")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="collabots bag info",
                                     description="Print a bag's duration, times, sizes and message counts.")
    parser.add_argument("bag", nargs="+", help="a .mcap file, a rosbag2 bag directory, or several .mcap files")
    parser.add_argument("--recover", action="store_true",
                        help="describe the readable part of a damaged file instead of failing")
    parser.add_argument("--no-check", action="store_true",
                        help="do not verify chunk CRCs and indexes first (faster on large files)")
    args = parser.parse_args(argv)
    try:
        target = args.bag[0] if len(args.bag) == 1 else args.bag
        checks = None if args.no_check else [check_file(f) for f in bag_files(target)]
        damaged = [c for c in checks or [] if not c.healthy]
        if damaged and not args.recover:
            for c in damaged:
                print(f"bag info: {c.line()}; `collabots bag info --recover` describes it, "
                      f"`collabots bag recover` salvages it", file=sys.stderr)
            return 1
        try:
            reader = BagReader(target, recover=args.recover)
        except BagError as exc:
            if not (checks is None and "readable with recovery" in str(exc)):
                raise
            print(f"bag info: {exc}", file=sys.stderr)
            return 1
        print(format_info(reader, checks))
    except BrokenPipeError:  # `| head` closed the pipe: nothing left to say
        return 0
    except Exception as exc:  # noqa: BLE001 - a user gets one line, never a traceback
        print(error_line("bag info", args.bag[0], exc), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
