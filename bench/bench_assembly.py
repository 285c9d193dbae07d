"""Self-assembly on gap.yaml (real pybullet, no ROS): success rate and time to reach the light
against robot count, with and without layer 5; writes docs/_bench_assembly.md.

Usage: python bench/bench_assembly.py [--seeds 5] [--until 150] [--counts 3 4 6] [--follow-gap 0.6]
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from collabots_ros.sim.assembly_harness import AssemblyHarness, HarnessParams, gap_scenario  # noqa: E402


def machine() -> str:
    try:
        cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if ln.startswith("Model name")), "?")
    except OSError:
        model = platform.processor() or "?"
    return f"{os.cpu_count()} cores, {model}, Python {platform.python_version()}"


def run(count: int, seed: int, assemble: bool, until: float, follow_gap: float) -> tuple[bool, float, int, int, int, float]:
    need = 1 if count == 1 else 3
    t0 = time.perf_counter()
    with AssemblyHarness(gap_scenario(count, seed), assemble=assemble, seed=seed,
                         params=HarnessParams(follow_gap=follow_gap)) as h:
        r = h.run(until, need)
    return r.success, r.time, len(r.crossed), len(r.in_gap), r.max_links, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--until", type=float, default=150.0, help="sim-time bound (s)")
    ap.add_argument("--counts", type=int, nargs="+", default=[3, 4, 6])
    ap.add_argument("--follow-gap", type=float, default=0.6)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "_bench_assembly.md"))
    args = ap.parse_args()
    rows = []
    cases = [(1, False), (1, True)] + [(n, a) for n in args.counts for a in (False, True)]
    for count, assemble in cases:
        res = [run(count, s, assemble, args.until, args.follow_gap) for s in range(args.seeds)]
        ok = [r for r in res if r[0]]
        t_med = statistics.median(r[1] for r in ok) if ok else float("nan")
        row = (count, "on" if assemble else "off", f"{len(ok)}/{len(res)}",
               f"{t_med:.1f}" if ok else "-", f"{statistics.median(r[2] for r in res):g}",
               f"{statistics.median(r[3] for r in res):g}", f"{max(r[4] for r in res)}",
               f"{statistics.median(r[5] for r in res):.1f}")
        print(" | ".join(map(str, row)), flush=True)
        rows.append(row)
    lines = [
        "## Self-assembly on gap.yaml (`python bench/bench_assembly.py`)", "",
        f"Machine: {machine()}. Real pybullet (dt 1/120), 10 Hz control, harness approach = light slope"
        f" + weave, follow_gap {args.follow_gap} m; seeds 0..{args.seeds - 1}; bound {args.until:g} s sim.",
        "Success: 3 robots (1 for a lone robot) have stood on the target disc. Medians over seeds.", "",
        "| robots | layer 5 | success | time to 3 on target (s, median of successes) | crossed | fell into the gap | max links | wall s/run |",
        "|---|---|---|---|---|---|---|---|",
    ] + ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
