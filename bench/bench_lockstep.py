"""Lockstep against free-running over real processes (docs/lockstep.md): is a run repeatable, and what does the
barrier cost?

Repeatability: the default scenario (12 robots, one process each) for --duration sim s, seed --seed, run
- three times as it is (lockstep, as fast as the machine allows);
- with a busy loop on every core;
- with 4 robot nodes per process;
- paced to 1.0x real time;
- twice free-running, for contrast.
Each run's result.json (but its wall-clock fields and paths), series.csv and the /world/ground_truth and
/swarm/pose messages of its bag are compared with the first run's; for runs that differ, the largest distance
between a robot's final positions. Cost: the achieved real-time factor of lockstep and free-running at
real_time_factor 0, and the world's wall ms per period waiting for the robots' answers and stepping.

    .venv/bin/python -m bench.bench_lockstep [--duration 30] [--seed 3] [--write docs/_bench_lockstep.md]
Run it with nothing else on the machine; it prints the load average before and after.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.common import ROOT, commit, emit, load_average, machine, wait_for_idle
from mcap.reader import make_reader

WALL = {"wall_time", "series_csv", "plot_png", "arena_png", "pheromone_png", "bag"}
TOPICS = ("/world/ground_truth", "/swarm/pose")


def run(out: Path, seed: int, duration: float, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--seed", str(seed), "--duration", str(duration),
           "--out", str(out), "--no-markers", "--quiet", "--record", str(out / "run.mcap"),
           "--record-exclude", "/robot_*/sensors", "--record-exclude", "/robot_*/proximity", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=3600)
    res = json.loads((out / "result.json").read_text())
    bag: dict[str, list[bytes]] = {t: [] for t in TOPICS}
    with open(out / "run.mcap", "rb") as f:
        for _, ch, msg in make_reader(f).iter_messages(topics=list(TOPICS)):
            bag[ch.topic].append(bytes(msg.data))
    world = (out / "logs" / "world.log").read_text(errors="replace")
    if res["died"] or r.returncode:
        print(f"  run failed (exit {r.returncode}, died {res['died']}): {r.stdout[-800:]}\n  world: {world[-800:]}",
              flush=True)
    walls = re.search(r"waiting for answers median ([\d.]+), stepping and publishing median ([\d.]+)", world)
    rtfs = [float(x) for x in re.findall(r"real-time factor\s+([\d.]+)", world)][2:]  # past the start
    return {"res": {k: v for k, v in res.items() if k not in WALL}, "series": (out / "series.csv").read_text(),
            "bag": {t: sorted(v) for t, v in bag.items()}, "wall": res["wall_time"], "rc": r.returncode,
            "rtf": sorted(rtfs)[len(rtfs) // 2] if rtfs else math.nan,
            "wait_ms": float(walls.group(1)) if walls else math.nan, "step_ms": float(walls.group(2)) if walls else math.nan}


def compare(a: dict, b: dict) -> tuple[bool, str]:
    same = a["res"] == b["res"] and a["series"] == b["series"] and a["bag"] == b["bag"]
    if same:
        return True, "identical"
    pa, pb = a["res"]["final_positions"], b["res"]["final_positions"]
    dmax = max((math.dist(pa[k], pb[k]) for k in pa if k in pb), default=math.nan)
    fields = [k for k in a["res"] if a["res"][k] != b["res"].get(k)]
    return False, f"differs: {', '.join(fields[:6])}; final positions up to {dmax:.2f} m apart"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--write", default=None, help="write the table (markdown) to this file")
    a = ap.parse_args()
    load0 = wait_for_idle()
    cases = [("lockstep, repeat 1", []), ("lockstep, repeat 2", []), ("lockstep, repeat 3", []),
             ("lockstep, a busy loop on every core", ["HOG"]), ("lockstep, 4 nodes per process", ["--nodes-per-process", "4"]),
             ("lockstep, paced to 1.0x", ["--real-time-factor", "1.0"]),
             ("free-running, repeat 1", ["--free-running"]), ("free-running, repeat 2", ["--free-running"])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = free = None
        for k, (name, extra) in enumerate(cases):
            hogs = []
            if "HOG" in extra:
                extra = [x for x in extra if x != "HOG"]
                hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
            try:
                r = run(Path(tmp) / f"run{k}", a.seed, a.duration, *extra)
            finally:
                for h in hogs:
                    h.kill()
                    h.wait()
            ref = base if "lockstep" in name else free
            same, how = (True, "(reference)") if ref is None else compare(ref, r)
            if "lockstep" in name and base is None:
                base = r
            if "free-running" in name and free is None:
                free = r
            fm = r["res"]
            rows.append((name, how, fm["formed_at"], fm["final_delta"], r["wall"], r["rtf"], r["wait_ms"], r["step_ms"]))
            print(f"{name:40s} {how:60s} formed {fm['formed_at']}, Δ {fm['final_delta']:.2f}, wall {r['wall']:.1f} s, "
                  f"rtf {r['rtf']:.2f}, wait {r['wait_ms']:.2f} ms, step {r['step_ms']:.2f} ms", flush=True)
    load1 = load_average()
    lines = [f"Machine: {machine()}; commit {commit()}; load average {load0:.2f} before, {load1:.2f} after "
             f"(the busy-loop run included). Default scenario, 12 robots, seed {a.seed}, {a.duration:g} sim s. "
             f"`.venv/bin/python -m bench.bench_lockstep --duration {a.duration:g} --seed {a.seed}`", "",
             "| run | against the first run of its mode | formed at (sim s) | final Δ | wall s | world rtf (median) | "
             "wall ms per period waiting for answers | wall ms per period stepping and publishing |",
             "|---|---|---|---|---|---|---|---|"]
    for name, how, formed, delta, wall, rtf, wait, step in rows:
        lines.append(f"| {name} | {how} | {formed if formed is not None else '—'} | {delta:.2f} | {wall:.1f} | {rtf:.2f} | "
                     f"{wait:.2f} | {step:.2f} |")
    emit(lines, a.write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
