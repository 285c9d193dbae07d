"""`collabots experiment ordering`: Δ against |V| over several seeds beside Table 1, and the stopping study.

This verb runs the swarms (one `swarm` run per seed, its progress lines shown) and prints; the
measurements are collabots_ros.metrics.experiment. `--report-only` re-reads the runs' series.csv under
--out instead of running them again.
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.arguments import VerbParser

HELP = "Δ against |V| over several seeds beside Table 1, and a desired Δ as stopping target; PNG plot"


def parse(argv: list[str]):
    ap = VerbParser(prog="collabots experiment ordering",
                    description="Ordering factor against |V| over several seeds (the paper's Table 1), |V| read "
                                "two ways: |sum v_i / N| / v_max and the mean speed / v_max.")
    ap.add_argument("--scenario", default="default", help="scenario name or YAML path [default]")
    ap.add_argument("--robots", type=int, default=20, help="robots per run; 0 = the scenario's [20]")
    ap.add_argument("--seeds", type=int, default=3, help="number of runs, seeds first-seed.. [3]")
    ap.add_argument("--first-seed", type=int, default=1, help="seed of the first run [1]")
    ap.add_argument("--duration", type=float, default=120.0, help="sim s per run [120]")
    ap.add_argument("--nodes-per-process", type=int, default=1, help="robot nodes sharing a process [1]")
    # the world does not wait for slow robots: on an idle machine an unpaced world would outrun 20+ of them
    ap.add_argument("--real-time-factor", type=float, default=1.0,
                    help="world speed at most; 0 = as fast as the machine allows [1]")
    ap.add_argument("--until-formed", action="store_true",
                    help="end a run once Δ >= 0.8 has held for 3 sim s (the stopping study then sees Δ above "
                         "0.8 only if it is reached within those 3 s)")
    ap.add_argument("--progress", type=float, default=10.0, help="sim s between a run's progress lines [10]")
    ap.add_argument("--targets", default="0.2,0.4,0.6,0.8,1.0",
                    help="desired ordering factors for the stopping study [0.2,0.4,0.6,0.8,1.0]")
    ap.add_argument("--out", default="out/ordering", help="runs' outputs (seed<N>/), table and plot [out/ordering]")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: the table and plot from the seed<N>/series.csv already under --out")
    a = ap.parse_args(argv)
    for opt, where in (("--out", a.out), ("--doc", getattr(a, "doc", None))):
        if where is not None and Path(where).exists() and (Path(where).is_dir()) == (opt == "--doc"):
            ap.error(f"{opt} {where!r}: " + ("is a directory" if opt == "--doc" else "exists and is not a directory"))
    try:
        a.targets = [float(t) for t in a.targets.split(",")]
    except ValueError:
        ap.error(f"--targets must be comma-separated numbers (got {a.targets!r})")
    if a.seeds < 1:
        ap.error(f"--seeds must be >= 1 (got {a.seeds})")
    if a.robots < 0:
        ap.error(f"--robots must be >= 0 (got {a.robots})")
    if a.nodes_per_process < 1:
        ap.error(f"--nodes-per-process must be >= 1 (got {a.nodes_per_process})")
    for name in ("duration", "progress"):
        if not getattr(a, name) > 0 or not math.isfinite(getattr(a, name)):
            ap.error(f"--{name} must be a number > 0 (got {getattr(a, name)})")
    if not a.real_time_factor >= 0 or not math.isfinite(a.real_time_factor):
        ap.error(f"--real-time-factor must be >= 0 (got {a.real_time_factor})")
    return ap, a


def cpu_model() -> str:
    """The CPU's name (platform.processor() is empty on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def seeds(a) -> list[int]:
    return list(range(a.first_seed, a.first_seed + a.seeds))


def run_all(ap, a) -> tuple[list, list[str]]:
    """One swarm run per seed, its progress shown; the runs' samples and what died or wedged."""
    from collabots_ros.sim.scenario import ScenarioError
    from collabots_ros.launcher.config import RunConfig, UsageError
    from collabots_ros.launcher.run import Swarm
    runs, trouble, walls = [], [], []
    for k, seed in enumerate(seeds(a), 1):
        eta = f", about {sum(walls) / len(walls) * (a.seeds - k + 1) / 60:.0f} wall min left" if walls else ""
        print(f"[{k}/{a.seeds}] scenario {a.scenario}, {a.robots or 'its'} robots, seed {seed}, "
              f"{a.duration:g} sim s, {a.nodes_per_process} node(s) per process{eta}", flush=True)
        config = RunConfig(scenario=a.scenario, seed=seed, duration=a.duration, robots=a.robots,
                           real_time_factor=a.real_time_factor, nodes_per_process=a.nodes_per_process,
                           progress=a.progress, out=str(Path(a.out) / f"seed{seed}"), until_formed=a.until_formed)
        try:
            sw = Swarm(config.checked())
        except (UsageError, ScenarioError, FileNotFoundError, ValueError) as e:
            ap.error(str(e))
        wall0 = time.monotonic()
        res = sw.run()
        if sw.interrupted:  # Ctrl-C ends the experiment, not only the current run; that run is not kept
            print(f"ordering experiment: stopped by signal {sw.interrupted} during seed {seed}; the seeds before "
                  f"it are in {a.out}", file=sys.stderr, flush=True)
            raise SystemExit(128 + sw.interrupted)
        walls.append(time.monotonic() - wall0)
        runs.append(sw.samples)
        for what in res.died + [f"robot {i} wedged" for i in res.wedged]:
            trouble.append(f"seed {seed}: {what}")
        formed = f"formed at {res.formed_at:.1f} sim s" if res.formed_at is not None else \
            f"not formed (max Δ {res.max_delta:.2f})"
        print(f"[{k}/{a.seeds}] seed {seed}: {formed}, {len(sw.samples)} samples over {res.sim_time:.1f} sim s "
              f"in {walls[-1]:.0f} wall s" + (f"; {'; '.join(res.died)}" if res.died else ""), flush=True)
    return runs, trouble


def read_runs(ap, a) -> list:
    from collabots_ros.metrics.experiment import read_series
    runs = []
    for seed in seeds(a):
        path = Path(a.out) / f"seed{seed}" / "series.csv"
        try:
            runs.append(read_series(path))
        except (OSError, ValueError) as e:
            ap.error(f"--report-only: {e}" if isinstance(e, ValueError) else f"--report-only: cannot read {path}")
    return runs


def main(argv: list[str]) -> int:
    ap, a = parse(argv)
    from collabots_ros.metrics.experiment import (
        ordering_report,
        reading_error,
        stopping_study,
        table1,
        table1_markdown,
    )
    from collabots_ros.viz.report import plot_experiment
    load0 = os.getloadavg()
    runs, trouble = (read_runs(ap, a), []) if a.report_only else run_all(ap, a)
    load1 = os.getloadavg()
    study = stopping_study(runs, a.targets)
    rows = table1(runs)
    print("\n" + ordering_report(runs, study))
    out = Path(a.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.error(f"--out {a.out!r}: {e.strerror}")
    png = plot_experiment(runs, study, out / "ordering_experiment.png")
    atomic.write_text(out / "table1.md", table1_markdown(rows) + "\n")
    summary = {"scenario": a.scenario, "robots": a.robots, "seeds": seeds(a), "duration": a.duration,
               "nodes_per_process": a.nodes_per_process, "samples": [len(r) for r in runs],
               "machine": {"platform": platform.platform(), "processor": cpu_model(), "cores": os.cpu_count()},
               "loadavg_start": load0, "loadavg_end": load1, "report_only": a.report_only,
               "bins": [{"label": r.label, "samples": r.n, "runs": r.runs, "v_norm": r.v_norm,
                         "speed_norm": r.speed_norm, "paper": r.paper} for r in rows],
               "error": {reading: reading_error(rows, reading) for reading in ("v_norm", "speed_norm")},
               "trouble": trouble}
    atomic.write_text(out / "table1.json", json.dumps(summary, indent=2, allow_nan=True) + "\n")
    print(f"\nload average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end ({os.cpu_count()} cores)")
    print(f"plot: {png}\ntable: {out / 'table1.md'}, {out / 'table1.json'}")
    for line in trouble:
        print(f"trouble: {line}")
    return 1 if trouble else 0
