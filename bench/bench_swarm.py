"""Swarm benchmark: N robot processes + the world at 10 Hz control, as fast as the machine allows.

For each N: achieved real-time factor, CPU per robot process, and per robot per sim second the swarm
messages received (delivered in range + dropped by the distance check), with the DDS content filter on
and off, at constant density (the arena grows with N). Prints a table and writes docs/_bench_swarm.md.

    .venv/bin/python bench/bench_swarm.py [--robots 10 20 40] [--duration 20]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TICK = os.sysconf("SC_CLK_TCK")


def scenario_for(n: int, path: Path) -> Path:
    side = round(1.6 * math.sqrt(n) + 1.0, 2)  # about 2.6 m^2 per robot: constant density
    path.write_text(f"""name: bench{n}
seed: 1
arena: {{width: {side}, height: {side}}}
terrain: {{roughness: 0.003, resolution: 32, obstacles: [], difficult_zones: []}}
targets:
  - {{center: [{side - 0.6}, {side - 0.6}], radius: 0.3}}
robots:
  count: {n}
  start: {{center: [{side / 2}, {side / 2}], radius: {side * 0.42}}}
""")
    return path


def cpu_seconds(pid: int) -> float | None:
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / TICK
    except (OSError, IndexError, ValueError):
        return None


def run(n: int, duration: float, content_filter: bool, tmp: Path) -> dict:
    out = tmp / f"n{n}_{'cft' if content_filter else 'plain'}"
    scn = scenario_for(n, tmp / f"bench{n}.yaml")
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(scn), "--duration", str(duration),
           "--real-time-factor", "0", "--out", str(out), "--progress", "5", "--stagger", "0.1",
           "--robot-param", f"content_filter:={'true' if content_filter else 'false'}"]
    cpu: dict[str, float] = {}
    done = threading.Event()

    def sample():
        while not done.is_set():
            if (out / "pids.json").exists():
                for name, pid in json.loads((out / "pids.json").read_text()).items():
                    c = cpu_seconds(pid)
                    if c is not None:
                        cpu[name] = c
            time.sleep(0.5)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - t0
    done.set()
    th.join()
    rtf = [float(m) for m in re.findall(r"rtf\s+([\d.]+)", r.stdout)[2:]]  # skip start-up lines
    received, delivered = [], []
    for log in (out / "logs").glob("robot_*.log"):
        m = re.search(r"delivered (\d+), out of range (\d+)", log.read_text(errors="replace"))
        if m:
            d, o = int(m.group(1)), int(m.group(2))
            delivered.append(d / duration)
            received.append((d + o) / duration)
    robot_cpu = [v for k, v in cpu.items() if k.startswith("robot")]
    res = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    sim = res.get("sim_time", duration) or duration
    return {"n": n, "filter": content_filter, "wall": wall, "rtf_median": statistics.median(rtf) if rtf else math.nan,
            "cpu_per_robot_per_sim_s": statistics.median(robot_cpu) / sim if robot_cpu else math.nan,
            "world_cpu_per_sim_s": cpu.get("world", math.nan) / sim,
            "received": statistics.median(received) if received else math.nan,
            "delivered": statistics.median(delivered) if delivered else math.nan, "rc": r.returncode}


def machine() -> str:
    model = ""
    try:
        model = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                     if ln.startswith("model name"))
    except StopIteration:
        pass
    return f"{os.cpu_count()} cores, {model}, Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, nargs="+", default=[10, 20, 40])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_swarm.md"))
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-swarm-") as tmp:
        for n in a.robots:
            for cft in (True, False):
                print(f"N={n} content_filter={cft} ...", flush=True)
                row = run(n, a.duration, cft, Path(tmp))
                print(f"   rtf {row['rtf_median']:.2f}, cpu/robot {row['cpu_per_robot_per_sim_s']:.3f} s per sim s, "
                      f"received {row['received']:.1f}/s, delivered {row['delivered']:.1f}/s (wall {row['wall']:.0f} s)",
                      flush=True)
                rows.append(row)
    lines = ["## Swarm of robot processes (bench/bench_swarm.py)", "",
             f"Machine: {machine()} (at the end of the run). World + N robot processes, 10 Hz control, "
             f"real_time_factor 0 (as fast as possible), {a.duration:g} sim s per run, constant density "
             "(~2.6 m² per robot). CPU = user+system seconds per sim second (median robot process). Received = "
             "swarm messages per robot per sim second that reached the robot process (median); delivered = "
             "those within comm_range.", "",
             "| robots | content filter | achieved RTF (median) | CPU per robot [s/sim s] | world CPU [s/sim s] | received /robot/s | delivered /robot/s |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']} | {'on' if r['filter'] else 'off'} | {r['rtf_median']:.2f} | "
                     f"{r['cpu_per_robot_per_sim_s']:.3f} | {r['world_cpu_per_sim_s']:.3f} | {r['received']:.1f} | "
                     f"{r['delivered']:.1f} |")
    lines.append("")
    for n in a.robots:
        on = next(r for r in rows if r["n"] == n and r["filter"])
        off = next(r for r in rows if r["n"] == n and not r["filter"])
        if off["received"] > 0:
            lines.append(f"- N={n}: received with filter / without = {on['received'] / off['received']:.2f}; "
                         f"RTF with / without = {on['rtf_median'] / off['rtf_median']:.2f}")
    lines.append("- With the filter on, a robot that moved 0.5 m subscribes anew and keeps the old subscriptions "
                 "for 1 s (collabots_ros/nodes/filtered.py), so received includes that overlap's duplicates.")
    lines.append("- The load figure is the 1-minute load average when the run ended; a nice'd single-process job "
                 "may have run beside it.")
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
