"""`collabots experiment size`: the swarm-size question, a run per robot count and seed (lockstep, until the
perimeter forms or the horizon; by default in the scenario scaled to each count, so the density stays the
scenario's), then a table and a plot of formation, ordering factor and messages per robot against N
(collabots_ros.metrics.size_report). `--report-only` re-reads the runs' result.json.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.arguments import VerbParser

HELP = "formation time, ordering factor and messages per robot against the swarm size; table and PNG"


def parse(argv: list[str]):
    ap = VerbParser(prog="collabots experiment size",
                    description="One lockstep run per robot count and seed, until the perimeter forms (Δ >= 0.8 held "
                                "3 sim s) or --duration; a table and a plot against the robot count.")
    ap.add_argument("--scenario", default="large", help="scenario name or YAML path; it must hold the largest "
                    "count [large: 200 robots at the default scenario's density]")
    ap.add_argument("--robots", default="10,20,50,100,200", help="robot counts, comma-separated [10,20,50,100,200]")
    ap.add_argument("--fixed-arena", action="store_true", help="every count in the scenario's own arena (the "
                    "density grows with the count); default: the arena scaled to each count (swarm --scale-arena)")
    ap.add_argument("--seeds", type=int, default=5, help="runs per count, seeds first-seed.. [5]")
    ap.add_argument("--first-seed", type=int, default=1, help="seed of the first run [1]")
    ap.add_argument("--duration", type=float, default=150.0, help="horizon, sim s per run [150]")
    ap.add_argument("--nodes-per-process", type=int, default=0, help="robot nodes per process; 0 = swarm's "
                    "default for the count [0]")
    ap.add_argument("--progress", type=float, default=25.0, help="sim s between a run's progress lines [25]")
    ap.add_argument("--out", default="out/size", help="runs' outputs (n<N>_seed<S>/), table and plot [out/size]")
    ap.add_argument("--report-only", action="store_true", help="run nothing: the table and plot from the runs' "
                    "result.json already under --out")
    a = ap.parse_args(argv)
    try:
        a.robots = sorted({int(x) for x in a.robots.split(",") if x.strip()})
    except ValueError:
        ap.error(f"--robots must be comma-separated whole numbers (got {a.robots!r})")
    if not a.robots or min(a.robots) < 1:
        ap.error(f"--robots must name counts >= 1 (got {a.robots})")
    if a.seeds < 1:
        ap.error(f"--seeds must be >= 1 (got {a.seeds})")
    if a.nodes_per_process < 0:
        ap.error(f"--nodes-per-process must be >= 0 (got {a.nodes_per_process})")
    for name in ("duration", "progress"):
        if not getattr(a, name) > 0 or not math.isfinite(getattr(a, name)):
            ap.error(f"--{name} must be a number > 0 (got {getattr(a, name)})")
    if Path(a.out).exists() and not Path(a.out).is_dir():
        ap.error(f"--out {a.out!r}: exists and is not a directory")
    return ap, a


def run_dir(a, n: int, seed: int) -> Path:
    return Path(a.out) / f"n{n}_seed{seed}"


def run_all(ap, a) -> dict[int, list[dict]]:
    """Every (count, seed) run, its progress shown; checked against the scenario before any process starts."""
    from collabots_ros.launcher.config import RunConfig, UsageError
    from collabots_ros.launcher.plan import RunPlan
    from collabots_ros.launcher.run import Swarm
    from collabots_ros.param_spec import ParameterError
    from collabots_ros.sim.scenario import ScenarioError
    jobs = [(n, seed) for n in a.robots for seed in range(a.first_seed, a.first_seed + a.seeds)]
    configs = []
    for n, seed in jobs:
        config = RunConfig(scenario=a.scenario, seed=seed, duration=a.duration, robots=n, until_formed=True,
                           scale_arena=not a.fixed_arena,
                           nodes_per_process=a.nodes_per_process, progress=a.progress, no_plots=True,
                           out=str(run_dir(a, n, seed)))
        try:
            configs.append(config.checked())
            if seed == a.first_seed:  # the scenario must hold n robots: said here, before any process starts
                with tempfile.TemporaryDirectory(prefix="collabots-size-") as tmp:  # (a plan makes its out/)
                    RunPlan(dataclasses.replace(configs[-1], out=tmp))
        except (UsageError, ScenarioError, ParameterError, FileNotFoundError, ValueError) as e:
            ap.error(str(e))
    runs: dict[int, list[dict]] = {}
    walls: list[float] = []
    for k, ((n, seed), config) in enumerate(zip(jobs, configs), 1):
        print(f"[{k}/{len(jobs)}] {n} robots, seed {seed}, up to {a.duration:g} sim s", flush=True)
        sw = Swarm(config)
        wall0 = time.monotonic()
        res = sw.run()
        if sw.interrupted:  # Ctrl-C ends the experiment; the runs before it are kept
            print(f"size experiment: stopped by signal {sw.interrupted} at {n} robots, seed {seed}; the runs before "
                  f"it are in {a.out}", file=sys.stderr, flush=True)
            raise SystemExit(128 + sw.interrupted)
        walls.append(time.monotonic() - wall0)
        runs.setdefault(n, []).append(json.loads((run_dir(a, n, seed) / "result.json").read_text()))
        formed = f"formed at {res.formed_at:.1f} sim s" if res.formed_at is not None else \
            f"not formed (max Δ {res.max_delta:.2f})"
        print(f"[{k}/{len(jobs)}] {n} robots, seed {seed}: {formed}, {walls[-1]:.0f} wall s"
              + (f"; {'; '.join(res.died)}" if res.died else ""), flush=True)
    return runs


def read_runs(ap, a) -> dict[int, list[dict]]:
    runs: dict[int, list[dict]] = {}
    for n in a.robots:
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            path = run_dir(a, n, seed) / "result.json"
            try:
                runs.setdefault(n, []).append(json.loads(path.read_text()))
            except (OSError, ValueError):
                ap.error(f"--report-only: cannot read {path}")
    return runs


def main(argv: list[str]) -> int:
    ap, a = parse(argv)
    from collabots_ros.metrics.size_report import size_markdown, size_rows
    from collabots_ros.viz.report import plot_size
    load0 = os.getloadavg()
    runs = read_runs(ap, a) if a.report_only else run_all(ap, a)
    rows = size_rows(runs, a.duration)
    table = size_markdown(rows, a.duration)
    print("\n" + table)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    png = plot_size(runs, rows, a.duration, out / "swarm_size.png")
    atomic.write_text(out / "swarm_size.md", table + "\n")
    trouble = [f"{n} robots, seed {r['seed']}: {d}" for n, rs in runs.items() for r in rs for d in r.get("died", [])]
    summary = {"scenario": a.scenario, "scaled_arena": not a.fixed_arena, "robots": a.robots, "seeds": a.seeds, "first_seed": a.first_seed,
               "duration": a.duration, "loadavg_start": load0, "loadavg_end": os.getloadavg(),
               "rows": [vars(r) for r in rows], "trouble": trouble}
    atomic.write_text(out / "swarm_size.json", json.dumps(summary, indent=2, allow_nan=True) + "\n")
    print(f"\nplot: {png}\ntable: {out / 'swarm_size.md'}, {out / 'swarm_size.json'}")
    for line in trouble:
        print(f"trouble: {line}")
    return 1 if trouble else 0
