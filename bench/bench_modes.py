"""Lockstep against free-running on the same seeds: formation rate and time (docs/lockstep.md).

For each seed, the 8-robot perimeter scenario (test/data/perimeter8.yaml) until the perimeter forms or
--duration sim s, once in lockstep (as fast as the machine allows) and once free-running at
--free-rtf (1.5x real time, as the free-running runtime tests ran). Prints and writes (--write) a table:
per mode, runs formed, the median and range of the formation time, and per seed both times.

    .venv/bin/python -m bench.bench_modes --seeds 20 [--write docs/_bench_modes.md]
Free-running runs depend on the load: run it with nothing else on the machine (the load is recorded).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.common import ROOT, commit, emit, load_average, machine, wait_for_idle

SCENARIO = ROOT / "test" / "data" / "perimeter8.yaml"


def run(out: Path, seed: int, duration: float, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", str(seed),
           "--duration", str(duration), "--until-formed", "--out", str(out), "--no-markers", "--quiet", *extra]
    subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=3600)
    return json.loads((out / "result.json").read_text())


def summary(times: list[float | None]) -> str:
    ok = [t for t in times if t is not None]
    if not ok:
        return f"0 of {len(times)}"
    return (f"{len(ok)} of {len(times)}; median {statistics.median(ok):.1f} s, range {min(ok):.1f}-{max(ok):.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--free-rtf", type=float, default=1.5)
    ap.add_argument("--write", default=None)
    a = ap.parse_args()
    loads = [wait_for_idle()]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, a.seeds + 1):
            lock = run(Path(tmp) / f"l{seed}", seed, a.duration)
            free = run(Path(tmp) / f"f{seed}", seed, a.duration, "--free-running", "--real-time-factor", str(a.free_rtf))
            loads.append(load_average())
            rows.append((seed, lock["formed_at"], free["formed_at"], lock["wall_time"], free["wall_time"]))
            print(f"seed {seed}: lockstep {lock['formed_at']} ({lock['wall_time']:.0f} wall s), free-running "
                  f"{free['formed_at']} ({free['wall_time']:.0f} wall s)", flush=True)
    lines = [f"Machine: {machine()}; commit {commit()}; load average {min(loads):.2f}-{max(loads):.2f} over the sweep. "
             f"test/data/perimeter8.yaml (8 robot processes), seeds 1-{a.seeds}, until formed or {a.duration:g} sim s; "
             f"lockstep as fast as the machine allows, free-running at {a.free_rtf:g}x. "
             f"`.venv/bin/python -m bench.bench_modes --seeds {a.seeds}`", "",
             "| mode | formed | median wall s per run |", "|---|---|---|",
             f"| lockstep | {summary([r[1] for r in rows])} | {statistics.median(r[3] for r in rows):.0f} |",
             f"| free-running | {summary([r[2] for r in rows])} | {statistics.median(r[4] for r in rows):.0f} |", "",
             "| seed | lockstep formed at (sim s) | free-running formed at (sim s) |", "|---|---|---|"]
    lines += [f"| {s} | {lf if lf is not None else '—'} | {ff if ff is not None else '—'} |" for s, lf, ff, _, _ in rows]
    emit(lines, a.write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
