"""`collabots`: the project's verbs.

    collabots bag info FILE [--recover]       like `ros2 bag info`
    collabots bag check FILE ...              verify chunk CRCs, indexes and the summary (exit 1: damaged)
    collabots bag recover DAMAGED OUT         copy the complete chunks of a cut or damaged bag
    collabots experiment ordering [...]       the paper's Table 1 over several seeds, plus the stopping study
    collabots params [robot|world]            every node parameter as a Markdown table
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


def _bag(argv: list[str]) -> int:
    if not argv or argv[0] not in ("info", "check", "recover"):
        print("usage: collabots bag {info FILE [--recover] | check FILE ... | recover DAMAGED OUT}", file=sys.stderr)
        return 2
    if argv[0] == "check":
        from collabots_ros.bag.check import main as check_main
        return check_main(argv[1:])
    if argv[0] == "info":
        from collabots_ros.bag.info import main as info_main
        return info_main(argv[1:])
    from collabots_ros.bag.recover import main as recover_main
    return recover_main(argv[1:])


def _params(argv: list[str]) -> int:
    from collabots_ros.nodes.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    from collabots_ros.nodes.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
    tables = {"robot": ROBOT_PARAMS + BEHAVIOUR_PARAMS, "world": WORLD_NODE_PARAMS + PHYSICS_PARAMS}
    which = argv or ["robot", "world"]
    for w in which:
        if w not in tables:
            print(f"collabots params: unknown node '{w}' (robot, world)", file=sys.stderr)
            return 2
        print(params_markdown(w, tables[w]))
    return 0


def params_markdown(node: str, specs) -> str:
    lines = [f"| {node} parameter | default | range | meaning |", "|---|---|---|---|"]
    for s in specs:
        rng = "" if s.lo is None else f"{s.lo} .. {s.hi}"
        d = ("true" if s.default else "false") if isinstance(s.default, bool) else s.default
        lines.append(f"| `{s.name}` | {d} | {rng} | {s.description} |")
    return "\n".join(lines)


def stopping_study(runs: list[list], targets: list[float]) -> list[dict]:
    """For each desired ordering factor X: the first time each run reached Δ >= X, and |V| then.

    A run stopped at 'Δ >= X' is the same run up to that moment (the robots never see Δ), so one set of
    full-length runs answers every X.
    """
    rows = []
    for x in targets:
        times, vs = [], []
        for samples in runs:
            hit = next((s for s in samples if s.delta >= x), None)
            if hit is not None:
                times.append(hit.t)
                vs.append(hit.v_norm)
        rows.append({"target": x, "reached": len(times), "runs": len(runs),
                     "median_time": _median(times), "median_v": _median(vs)})
    return rows


def _median(xs: list[float]) -> float:
    if not xs:
        return math.nan
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


def _experiment(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="collabots experiment ordering",
                                 description="Ordering factor against |V| over several seeds (the paper's Table 1).")
    ap.add_argument("kind", choices=["ordering"])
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
        targets = [float(t) for t in a.targets.split(",")]
    except ValueError:
        print(f"collabots experiment: --targets must be comma-separated numbers (got {a.targets!r})",
              file=sys.stderr)
        return 2
    if a.seeds < 1:
        print("collabots experiment: --seeds must be >= 1", file=sys.stderr)
        return 2
    from collabots_ros.metrics.formation import ordering_table
    from collabots_ros.report import plot_experiment
    from collabots_ros.swarm import Swarm, UsageError, parse_args
    runs, formed = [], []
    for seed in range(1, a.seeds + 1):
        print(f"[{seed}/{a.seeds}] scenario {a.scenario}, seed {seed} ...", flush=True)
        try:
            sa = parse_args(["--scenario", a.scenario, "--seed", str(seed), "--duration", str(a.duration),
                             "--robots", str(a.robots), "--real-time-factor", str(a.real_time_factor),
                             "--out", str(Path(a.out) / f"seed{seed}"), "--quiet"])
            sw = Swarm(sa)
        except (UsageError, FileNotFoundError, ValueError) as e:
            print(f"collabots experiment: {e}", file=sys.stderr)
            return 2
        res = sw.run()
        runs.append(sw.samples)
        formed.append(res.formed_at)
        print(f"      formed at {res.formed_at:.1f} s" if res.formed_at is not None else
              f"      not formed (max Δ {res.max_delta:.2f})", flush=True)
    pairs = [(s.delta, s.v_norm) for samples in runs for s in samples]
    rows = ordering_table(pairs)
    print("\nordering factor (Δ) | samples | measured mean |V|/v_max | paper |V|")
    for r in rows:
        mv = "   —  " if math.isnan(r.mean_v) else f"{r.mean_v:6.3f}"
        print(f"{r.label:>19} | {r.n:7d} | {mv:>23} | {r.paper_v}")
    print("\nstopping at a desired ordering factor (median over the runs that reached it):")
    print("desired Δ | reached | median time [sim s] | median |V|/v_max then")
    study = stopping_study(runs, targets)
    for row in study:
        print(f"{row['target']:9.2f} | {row['reached']}/{row['runs']:<5} | {row['median_time']:19.1f} | "
              f"{row['median_v']:.3f}")
    png = plot_experiment(runs, study, Path(a.out) / "ordering_experiment.png")
    print(f"\nplot: {png}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    verb, rest = argv[0], argv[1:]
    if verb == "bag":
        return _bag(rest)
    if verb == "params":
        return _params(rest)
    if verb == "experiment":
        return _experiment(rest)
    print(f"collabots: unknown verb '{verb}' (bag, experiment, params)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
