"""The shipped controller plug-ins over real processes, seed by seed (docs/behaviours.md).

Each example as test/runtime/test_runtime_plugins.py runs it (`swarm --controller NAME`, 12 robots six to a
process, lockstep, its scenario and duration) for seeds 1..N; prints the metric each seed gives against the
documented threshold, and with --write a markdown table. Lockstep makes each run the same on any machine and
at any load, so this is an outcome table, not a speed figure (wall seconds are given for information).

    python -m bench.bench_plugins [--seeds 3] [--write docs/_bench_plugins.md]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import commit, emit, load_average, machine

# name, scenario, sim s: as the runtime test
EXAMPLES = [("dispersion", "open", 30), ("aggregation", "scatter", 40), ("flocking", "open", 30),
            ("random_walk", "open", 30), ("majority", "two_targets", 40)]


def run(name: str, scenario: str, duration: float, seed: int, out: Path) -> tuple[dict, float]:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--controller", name, "--scenario", scenario,
           "--duration", str(duration), "--robots", "12", "--nodes-per-process", "6", "--no-markers",
           "--seed", str(seed), "--out", str(out), "--quiet"]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        raise SystemExit(f"bench_plugins: {name} seed {seed} exited {r.returncode}: {r.stderr.strip()[-300:]}")
    return json.loads((out / "result.json").read_text()), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--write", default=None, help="also write the table to this markdown file")
    a = ap.parse_args()
    load0 = load_average()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario, duration in EXAMPLES:
            cells, reached, walls, threshold, label = [], 0, [], None, ""
            for seed in range(1, a.seeds + 1):
                res, wall = run(name, scenario, duration, seed, Path(tmp) / f"{name}_{seed}")
                pat = res["pattern"]
                threshold, label = pat.get("threshold"), f"{pat['what']} ({pat['unit']})" if pat.get("unit") else pat["what"]
                cells.append(f"{pat['value']:.3g}" if pat.get("value") is not None else "-")
                reached += bool(pat.get("reached"))
                walls.append(wall)
                print(f"{name} seed {seed}: {pat['line']} ({wall:.0f} wall s)", flush=True)
            rows.append(f"| `{name}` | {scenario}, {duration} s | {label} | {threshold} | {' / '.join(cells)} | "
                        f"{reached} of {a.seeds} | {sum(walls) / len(walls):.0f} |")
    lines = [f"Machine: {machine()}; commit {commit()}; load {load0:.1f} at the start, {load_average():.1f} at the end.",
             "", f"| plug-in | scenario | metric | threshold | seeds 1-{a.seeds} | reached | wall s per run |",
             "|---|---|---|---|---|---|---|", *rows]
    emit(lines, a.write)


if __name__ == "__main__":
    main()
