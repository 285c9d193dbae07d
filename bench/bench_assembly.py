"""Self-assembly on gap.yaml (real pybullet, no ROS): success rate and time to reach the light
against robot count, with and without layer 5; writes docs/_bench_assembly.md.

Usage: python bench/bench_assembly.py [--seeds 5] [--until 150] [--counts 3 4 6 8] [--no-cliff]
                                     [--layer5 both|on|off] [--jobs 1] [--append]
"""
from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from collabots_ros.sim.assembly_harness import (
    AssemblyHarness,
    HarnessParams,
    gap_scenario,
)


def machine() -> str:
    try:
        cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if ln.startswith("Model name")), "?")
    except OSError:
        model = platform.processor() or "?"
    return f"{os.cpu_count()} cores, {model}, Python {platform.python_version()}"


def run(count: int, seed: int, assemble: bool, until: float, cliff: bool) -> tuple:
    need = 1 if count == 1 else 3
    t0 = time.process_time()
    with AssemblyHarness(gap_scenario(count, seed), assemble=assemble, seed=seed,
                         params=HarnessParams(cliff=cliff)) as h:
        r = h.run(until, need)
    cpu = time.process_time() - t0
    print(f"  robots {count} layer 5 {'on' if assemble else 'off'} seed {seed}: success {r.success} "
          f"cross {r.cross_time:.1f} s, at target {r.time:.1f} s, crossed {len(r.crossed)}, in gap {len(r.in_gap)}, "
          f"phases {sorted(r.phases.values())}, cpu {cpu:.1f} s", flush=True)
    return r.success, r.time, len(r.crossed), len(r.in_gap), r.max_links, cpu, r.cross_time, r.found_time


def median_or_dash(xs: list[float]) -> str:
    xs = [x for x in xs if math.isfinite(x)]
    return f"{statistics.median(xs):.1f}" if xs else "-"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--until", type=float, default=150.0, help="sim-time bound (s)")
    ap.add_argument("--counts", type=int, nargs="+", default=[3, 4, 6, 8])
    ap.add_argument("--no-cliff", action="store_true", help="robots without the cliff (drop) sensor")
    ap.add_argument("--layer5", choices=("both", "on", "off"), default="both", help="which cases to run")
    ap.add_argument("--jobs", type=int, default=1, help="runs in parallel (processes); CPU time is per run")
    ap.add_argument("--append", action="store_true", help="append the table to --out instead of replacing it")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "_bench_assembly.md"))
    args = ap.parse_args()
    rows = []
    load0 = os.getloadavg()
    modes = {"both": (False, True), "on": (True,), "off": (False,)}[args.layer5]
    cases = [(n, a) for n in [1, *args.counts] for a in modes]
    with concurrent.futures.ProcessPoolExecutor(max(1, args.jobs)) as pool:
        futures = {(count, assemble, s): pool.submit(run, count, s, assemble, args.until, not args.no_cliff)
                   for count, assemble in cases for s in range(args.seeds)}
    for count, assemble in cases:
        res = [futures[(count, assemble, s)].result() for s in range(args.seeds)]
        ok = [r for r in res if r[0]]
        row = (count, "on" if assemble else "off", f"{len(ok)}/{len(res)}",
               median_or_dash([r[6] for r in res]), median_or_dash([r[7] for r in res]),
               median_or_dash([r[1] for r in ok]),
               f"{statistics.median(r[2] for r in res):g}",
               f"{statistics.median(r[3] for r in res):g}", f"{max(r[4] for r in res)}",
               f"{statistics.median(r[5] for r in res):.1f}")
        print(" | ".join(map(str, row)), flush=True)
        rows.append(row)
    load1 = os.getloadavg()
    lines = [
        (f"## Self-assembly on gap.yaml{'' if args.layer5 == 'both' else ', layer 5 ' + args.layer5}"
         f" (`python bench/bench_assembly.py{'' if args.layer5 == 'both' else ' --layer5 ' + args.layer5}`)"), "",
        (f"Machine: {machine()}; {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; load average"
         f" (1, 5, 15 min) {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} at the start, {load1[0]:.1f} {load1[1]:.1f}"
         f" {load1[2]:.1f} at the end."),
        (f"Real pybullet (dt 1/120), the one simulation loop (sim.loop) at 10 Hz, each robot the real Controller"
        f" (layers 0-4, layer 5 = SelfAssembly when on), cliff sensor {'off' if args.no_cliff else 'on'};"
        f" seeds 0..{args.seeds - 1}; bound {args.until:g} s sim; counts 1 {' '.join(map(str, args.counts))};"
         f" layer 5 {args.layer5}; {args.jobs} run(s) in parallel."),
        ("Success: 3 robots (1 for a lone robot) have reached the target within the bound: on the disc or on its"
        " perimeter ring (centre within ring radius + one body radius of the disc's centre; layer 4 rings the"
        " disc, it does not park robots on it). Time to cross: sim s until 3 robots (1) are past the trench,"
        " median over the seeds where they got there; found: sim s when the first robot stood on the disc"
        " (median over the seeds where one did); time to the target: median over successes. Crossed / fell"
        " in: medians over seeds; max links: the most at once over all seeds; CPU s per run (process time)."), "",
        "| robots | layer 5 | success | time to cross (s) | found (s) | time to 3 at target (s) | crossed | fell into the gap | max links | CPU s/run |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ] + ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    old = Path(args.out).read_text() + "\n" if args.append and Path(args.out).exists() else ""
    Path(args.out).write_text(old + "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
