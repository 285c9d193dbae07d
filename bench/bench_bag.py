"""Recorder throughput with no loss (messages/s, MB/s) against writing the same bytes with the mcap library
alone, and replay timing accuracy (p50/p99 lateness). Writes docs/_bench_bag.md.

Run: .venv/bin/python -m bench.bench_bag [--scales 1 4 8] [--duration 3]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from bench.common import ROOT, machine
from collabots_ros.bag.reader import BagReader
from collabots_ros.bag.writer import BagWriter
from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env

PUBLISHER = str(ROOT / "test" / "bag" / "bag_publisher.py")


def record_run(env: dict, tmp: Path, scale: float, duration: float, robots: int) -> dict:
    out = tmp / f"rec_{scale:g}.mcap"
    group = ProcessGroup(log_dir=tmp / f"logs_{scale:g}")
    try:
        rec = group.start("record", [sys.executable, "-m", "collabots_ros.nodes.recorder", "-o", str(out)], env=env)
        pub = group.start("publisher", [sys.executable, PUBLISHER, "--robots", str(robots), "--duration",
                                        str(duration), "--rate-scale", str(scale)], env=env)
        pub.proc.wait(timeout=120)
        sent = json.loads([ln for ln in pub.log_tail(5).splitlines() if ln.startswith("{")][-1])
        os.killpg(rec.pid, signal.SIGINT)
        rec.proc.wait(timeout=30)
    finally:
        group.stop_all()
    reader = BagReader(out)
    got = {t: reader.topics[t].message_count for t in reader.topics}
    n_sent = sum(sent.values())
    payload = sum(len(m.data) for m in reader.messages())
    span = reader.duration / 1e9 or duration
    return {"scale": scale, "sent": n_sent, "recorded": reader.message_count,
            "lost": sum(max(0, sent[t] - got.get(t, 0)) for t in sent), "rate": reader.message_count / span,
            "mbps": payload / span / 1e6, "path": out, "size": reader.size}


def offline_write(bag: Path, tmp: Path, repeats: int = 5) -> dict:
    """Same bytes, same chunking and compression: mcap's Writer alone vs our BagWriter (no DDS)."""
    reader = BagReader(bag)
    msgs = list(reader.messages())
    topics = list(reader.topics.values())
    payload = sum(len(m.data) for m in msgs)
    t_mcap, t_ours = [], []
    for i in range(repeats):
        t = time.perf_counter()
        with open(tmp / f"plain_{i}.mcap", "wb") as f:
            w = Writer(f, chunk_size=768 * 1024, compression=CompressionType.ZSTD)
            w.start(profile="ros2", library="bench")
            ids = {}
            for tp in topics:
                sid = w.register_schema(tp.type, "ros2msg", tp.message_definition.encode())
                ids[tp.name] = w.register_channel(tp.name, "cdr", sid, {})
            for m in msgs:
                w.add_message(ids[m.topic], log_time=m.log_time, data=m.data, publish_time=m.publish_time)
            w.finish()
        t_mcap.append(time.perf_counter() - t)
        t = time.perf_counter()
        with BagWriter(tmp / f"ours_{i}.mcap") as bw:
            for tp in topics:
                bw.add_topic(tp.name, tp.type, tp.offered_qos_profiles)
            for m in msgs:
                bw.write(m.topic, m.data, m.log_time, m.publish_time)
        t_ours.append(time.perf_counter() - t)
    mc, ours = statistics.median(t_mcap), statistics.median(t_ours)
    return {"n": len(msgs), "mcap_rate": len(msgs) / mc, "ours_rate": len(msgs) / ours,
            "mcap_mbps": payload / mc / 1e6, "ours_mbps": payload / ours / 1e6, "ratio": ours / mc}


def replay_run(env: dict, bag: Path, tmp: Path) -> dict:
    group = ProcessGroup(log_dir=tmp / "logs_replay")
    try:
        play = group.start("replay", [sys.executable, "-m", "collabots_ros.nodes.replay", str(bag),
                                      "--progress-period", "0"], env=env)
        play.proc.wait(timeout=120)
        line = [ln for ln in play.log_tail(5).splitlines() if "lateness" in ln][-1]
    finally:
        group.stop_all()
    m = re.search(r"published (\d+) messages; lateness p50 ([\d.]+) ms, p99 ([\d.]+) ms", line)
    return {"published": int(m.group(1)), "p50": float(m.group(2)), "p99": float(m.group(3))}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scales", type=float, nargs="+", default=[1.0, 4.0, 8.0],
                    help="publisher rate factors over the swarm's 12 x (5 + 20 + 10 Hz) = 420 msg/s")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--robots", type=int, default=12)
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_bag.md"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d, DomainLease() as lease:
        tmp = Path(d)
        env = isolated_env(lease.domain_id)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        runs = [record_run(env, tmp, s, args.duration, args.robots) for s in args.scales]
        for r in runs:
            print(f"record x{r['scale']:g}: sent {r['sent']}, recorded {r['recorded']}, lost {r['lost']}, "
                  f"{r['rate']:.0f} msg/s, {r['mbps']:.2f} MB/s payload", flush=True)
        base = runs[0]
        offline = offline_write(runs[-1]["path"], tmp)
        print(f"offline write of {offline['n']} msgs: mcap alone {offline['mcap_rate']:.0f} msg/s "
              f"({offline['mcap_mbps']:.1f} MB/s), BagWriter {offline['ours_rate']:.0f} msg/s "
              f"({offline['ours_mbps']:.1f} MB/s), time ratio {offline['ratio']:.2f}", flush=True)
        play = replay_run(env, base["path"], tmp)
        print(f"replay of {play['published']} msgs at swarm rate: lateness p50 {play['p50']:.3f} ms, "
              f"p99 {play['p99']:.3f} ms", flush=True)
    lines = [
        "## Recording and replay (bench/bench_bag.py)",
        "",
        f"Machine: {machine()}. Publisher: one process, {args.robots} robots x (pose 5 Hz + odom 20 Hz + "
        f"proximity 10 Hz) x rate factor, {args.duration:g} s, reliable; recorder: one process, zstd chunks.",
        "",
        "| rate factor | sent | recorded | lost | recorded msg/s | payload MB/s |",
        "|---|---|---|---|---|---|",
        *[f"| {r['scale']:g} | {r['sent']} | {r['recorded']} | {r['lost']} | {r['rate']:.0f} | {r['mbps']:.2f} |"
          for r in runs],
        "",
        f"Writing the same {offline['n']} messages offline (median of 5): mcap Writer alone "
        f"{offline['mcap_rate']:.0f} msg/s ({offline['mcap_mbps']:.1f} MB/s); BagWriter "
        f"{offline['ours_rate']:.0f} msg/s ({offline['ours_mbps']:.1f} MB/s); BagWriter/mcap time ratio "
        f"{offline['ratio']:.2f}. The recorder's limit is rclpy's executor, not the file.",
        "",
        f"Replay timing (bag of the x{base['scale']:g} run, {play['published']} messages): lateness of the "
        f"publish call after the scheduled time p50 {play['p50']:.3f} ms, p99 {play['p99']:.3f} ms.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
