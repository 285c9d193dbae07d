"""Benchmark of the swarm-intelligence core: ACO controls on/off, PSO against pyswarms.

Run: python -m bench.bench_core [--seeds 10] [--out docs/_bench_core.md]
Prints progress and medians; writes a markdown snippet (merged into docs/benchmarks.md by tools/benchmarks_md.py).
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, machine
from collabots_ros.core.aco import ACOParams
from collabots_ros.core.pheromone import PheromoneParams
from collabots_ros.core.pso import BENCHMARKS, PSOParams, pso_minimize
from collabots_ros.core.trials import STAGNANT, reroute_trial

def converged_at(lengths: list[float], best: float, tol: float = 0.05) -> float:
    """First iteration from which the greedy trail stays within tol of the shortest path (nan: never)."""
    k = len(lengths)
    while k > 0 and lengths[k - 1] <= best * (1 + tol):
        k -= 1
    return float(k) if k < len(lengths) else math.nan


def aco_case(seed: int, pp: PheromoneParams, ap: ACOParams, iterations: int) -> dict:
    trial = reroute_trial(seed, pp, ap, iterations)
    stats, stats2 = trial.stats, trial.stats_after_block
    return {
        "ratio": trial.ratio,
        "conv": converged_at([x.trail_length for x in stats], trial.best),
        "stag": trial.stagnation(iterations),
        "branch": float(np.nanmean([x.branching for x in stats[10:]])),
        "ratio2": trial.ratio_after_block,
        "conv2": converged_at([x.trail_length for x in stats2], trial.best_after_block),
        "detour": trial.best_after_block / trial.best,
    }


ACO_CASES: list[tuple[str, dict, dict]] = [
    ("all controls on (defaults)", {}, {}),
    ("evaporation off", {"evaporation": False}, {}),
    ("aging off", {"aging": False}, {}),
    ("limiting+smoothing off", {"limiting": False}, {}),
    ("evaporation + limiting off", {"evaporation": False, "limiting": False}, {}),
    ("heuristic off (beta=0, no goal)", {}, {"beta": 0.0, "goal_heuristic": False}),
    ("adaptive alpha 0.5->2.0", {}, {"adaptive_alpha": True}),
    ("every arrival deposits (paper)", {}, {"deposit": "all"}),
]


def bench_aco(seeds: int, iterations: int) -> list[str]:
    rows = [
        f"ACO: 10x10 lattices with 3 random obstacles + a rough disc, {seeds} seeds, 10 ants, "
        f"{iterations} iterations, then one trail link on the shortest path blocked and {iterations} more.",
        "",
        "| case | trail / shortest (median) | within 5% | iterations to converge (median) "
        f"| stagnation iteration (branching <= {STAGNANT}) | mean branching it. 10+ "
        "| new shortest / old (median) | after block: within 5% | after block: iterations to re-converge |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, pp, ap in ACO_CASES:
        t0 = time.perf_counter()
        res = [aco_case(seed, PheromoneParams(**pp), ACOParams(**ap), iterations) for seed in range(seeds)]
        med = lambda key: float(np.nanmedian([r[key] for r in res])) if any(  # noqa: E731
            not math.isnan(r[key]) for r in res) else math.nan
        ok = sum(r["ratio"] <= 1.05 for r in res)
        ok2 = sum(r["ratio2"] <= 1.05 for r in res)
        rows.append(
            f"| {name} | {med('ratio'):.3f} | {ok}/{seeds} | {med('conv'):.1f} | {med('stag'):.1f} "
            f"| {med('branch'):.2f} | {med('detour'):.3f} | {ok2}/{seeds} | {med('conv2'):.1f} |"
        )
        print(f"  ACO {name}: {rows[-1]}  ({time.perf_counter() - t0:.1f} s)", flush=True)
    return rows


def bench_pso(seeds: int, dim: int, n: int, iters: int) -> list[str]:
    """pyswarms logs to report.log in the working directory (on import and per optimiser): run it in a temporary one."""
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        return pso_rows(seeds, dim, n, iters)


def pso_rows(seeds: int, dim: int, n: int, iters: int) -> list[str]:
    import pyswarms  # test/bench dependency only

    logging.getLogger("pyswarms").setLevel(logging.ERROR)
    options = dict(c1=1.49618, c2=1.49618, w=0.7298)
    rows = [
        f"PSO: {dim}-D, {n} particles x {iters} iterations = {n * iters} evaluations each, gbest, "
        f"w/c1/c2 = 0.7298/1.49618/1.49618, v_max = half the box per component, positions clipped "
        f"to the box (pyswarms bh_strategy='nearest'); {seeds} seeds, medians, same run.",
        "",
        "| function | core best | pyswarms best | best ratio core/pyswarms | core time (s) "
        "| pyswarms time (s) | time ratio core/pyswarms |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (f, b) in BENCHMARKS.items():
        ours, ref, t_ours, t_ref = [], [], [], []
        for seed in range(seeds):
            t0 = time.perf_counter()
            ours.append(pso_minimize(f, dim, (-b, b), n, iters, PSOParams(v_max=b, **options), seed).best_f)
            t_ours.append(time.perf_counter() - t0)
            np.random.seed(seed)
            opt = pyswarms.single.GlobalBestPSO(
                n, dim, options=options, bounds=(np.full(dim, -b), np.full(dim, b)),
                velocity_clamp=(-b, b), bh_strategy="nearest")
            t0 = time.perf_counter()
            ref.append(opt.optimize(f, iters, verbose=False)[0])
            t_ref.append(time.perf_counter() - t0)
        mo, mr = float(np.median(ours)), float(np.median(ref))
        to, tr = float(np.median(t_ours)), float(np.median(t_ref))
        rows.append(f"| {name} | {mo:.4g} | {mr:.4g} | {mo / mr:.2f} | {to:.3f} | {tr:.3f} | {to / tr:.2f} |")
        print(f"  PSO {rows[-1]}", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--pso-seeds", type=int, default=7)
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_core.md"))
    args = ap.parse_args()
    load0 = os.getloadavg()
    print(f"machine: {machine()}, numpy {np.__version__}; load {load0[0]:.2f}", flush=True)
    t0 = time.perf_counter()
    aco = bench_aco(args.seeds, args.iterations)
    pso = bench_pso(args.pso_seeds, 30, 30, 300)
    text = "\n".join(
        ["## Swarm core (bench/bench_core.py)", "",
         f"Machine: {machine()}, numpy {np.__version__}; 1-min load {load0[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end.", ""]
        + aco + [""] + pso
        + ["", f"Total bench time {time.perf_counter() - t0:.0f} s.", ""]
    )
    Path(args.out).write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
