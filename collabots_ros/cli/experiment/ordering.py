"""`collabots experiment ordering`: Δ against |V| over several seeds beside Table 1, and the stopping study.

This verb runs the swarms (one `swarm` run per seed) and prints; the measurements are
collabots_ros.metrics.experiment.
"""
from __future__ import annotations

from pathlib import Path

from collabots_ros.cli import VerbParser

HELP = "Δ against |V| over several seeds beside Table 1, and a desired Δ as stopping target; PNG plot"


def parse(argv: list[str]):
    ap = VerbParser(prog="collabots experiment ordering",
                    description="Ordering factor against |V| over several seeds (the paper's Table 1).")
    ap.add_argument("--scenario", default="small")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 1..N [3]")
    ap.add_argument("--duration", type=float, default=120.0, help="sim s per run [120]")
    ap.add_argument("--robots", type=int, default=0)
    ap.add_argument("--real-time-factor", type=float, default=1.5)
    ap.add_argument("--targets", default="0.2,0.4,0.6,0.8,1.0",
                    help="desired ordering factors for the stopping study [0.2,0.4,0.6,0.8,1.0]")
    ap.add_argument("--out", default="out/ordering")
    a = ap.parse_args(argv)
    try:
        a.targets = [float(t) for t in a.targets.split(",")]
    except ValueError:
        ap.error(f"--targets must be comma-separated numbers (got {a.targets!r})")
    if a.seeds < 1:
        ap.error(f"--seeds must be >= 1 (got {a.seeds})")
    return ap, a


def main(argv: list[str]) -> int:
    ap, a = parse(argv)
    from collabots_ros.metrics.experiment import ordering_report, stopping_study
    from collabots_ros.report import plot_experiment
    from collabots_ros.sim.scenario import ScenarioError
    from collabots_ros.swarm import Swarm, UsageError, parse_args
    runs = []
    for seed in range(1, a.seeds + 1):
        print(f"[{seed}/{a.seeds}] scenario {a.scenario}, seed {seed} ...", flush=True)
        try:
            sw = Swarm(parse_args(["--scenario", a.scenario, "--seed", str(seed), "--duration", str(a.duration),
                                   "--robots", str(a.robots), "--real-time-factor", str(a.real_time_factor),
                                   "--out", str(Path(a.out) / f"seed{seed}"), "--quiet"]))
        except (UsageError, ScenarioError, FileNotFoundError, ValueError) as e:
            ap.error(str(e))
        res = sw.run()
        runs.append(sw.samples)
        print(f"      formed at {res.formed_at:.1f} s" if res.formed_at is not None else
              f"      not formed (max Δ {res.max_delta:.2f})", flush=True)
    study = stopping_study(runs, a.targets)
    print("\n" + ordering_report(runs, study))
    png = plot_experiment(runs, study, Path(a.out) / "ordering_experiment.png")
    print(f"\nplot: {png}")
    return 0
