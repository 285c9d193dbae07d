"""Benchmark of the swarm-intelligence core: ACO controls on/off, PSO against pyswarms.

Run: python bench/bench_core.py [--seeds 10] [--out docs/_bench_core.md]
Prints progress and medians; writes a markdown snippet (merged into docs/benchmarks.md by the lead).
"""
from __future__ import annotations

import argparse
import logging
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from collabots_ros.core.aco import ACOParams, AntColony, greedy_trail  # noqa: E402
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable  # noqa: E402
from collabots_ros.core.pso import BENCHMARKS, PSOParams, pso_minimize  # noqa: E402
from collabots_ros.core.topomap import TopologicalMap  # noqa: E402

STAGNANT = 1.25


def make_map(seed: int) -> TopologicalMap:
    """Same generator as test/core/test_core_aco.py: 10 x 10 lattice, 3 obstacles, one rough disc."""
    rng = np.random.default_rng(seed)
    rects = []
    for _ in range(3):
        x0, y0 = rng.uniform(1, 7, 2)
        w, h = rng.uniform(1, 3, 2)
        rects.append((x0, y0, x0 + w, y0 + h))
    rough = tuple(rng.uniform(2, 6, 2))
    blocked = lambda x, y: any(a <= x <= c and b <= y <= d for a, b, c, d in rects)  # noqa: E731
    cost = lambda x1, y1, x2, y2: 3.0 if math.dist(((x1 + x2) / 2, (y1 + y2) / 2), rough) < 1.5 else 1.0  # noqa: E731
    return TopologicalMap.grid(0, 0, 9, 9, 1.0, blocked=blocked, cost=cost)


def converged_at(lengths: list[float], best: float, tol: float = 0.05) -> float:
    """First iteration from which the greedy trail stays within tol of the shortest path (nan: never)."""
    k = len(lengths)
    while k > 0 and lengths[k - 1] <= best * (1 + tol):
        k -= 1
    return float(k) if k < len(lengths) else math.nan


def aco_case(seed: int, pp: PheromoneParams, ap: ACOParams, iterations: int) -> dict:
    m = make_map(seed)
    s, t = m.nearest_place(0, 0), m.nearest_place(9, 9)
    sp, best = m.shortest_path(s, t)
    table = PheromoneTable(pp)
    colony = AntColony(m, table, ap, np.random.default_rng(seed))
    stats = colony.run(s, t, 10, iterations)
    trail, _ = greedy_trail(table, m, s, t)
    trail_edges = {frozenset(e) for e in zip(trail, trail[1:])}
    shared = [e for e in zip(sp, sp[1:]) if frozenset(e) in trail_edges] or list(zip(sp, sp[1:]))
    shared.sort(key=lambda e: abs(sp.index(e[0]) - len(sp) // 2))  # middle first
    for e in shared:  # block the first link whose loss keeps the target reachable
        m.block_link(*e)
        _, best2 = m.shortest_path(s, t)
        if math.isfinite(best2):
            break
        m.unblock_link(*e)
    colony.notify_change()
    stats2 = colony.run(s, t, 10, iterations)
    return {
        "ratio": stats[-1].trail_length / best,
        "conv": converged_at([x.trail_length for x in stats], best),
        "stag": next((x.iteration for x in stats if x.branching <= STAGNANT), iterations),
        "branch": float(np.nanmean([x.branching for x in stats[10:]])),
        "ratio2": stats2[-1].trail_length / best2,
        "conv2": converged_at([x.trail_length for x in stats2], best2),
        "detour": best2 / best,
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


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in out.splitlines() if ln.startswith("Model name")), "?")
    except OSError:
        model = "?"
    import os

    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--pso-seeds", type=int, default=7)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "_bench_core.md"))
    args = ap.parse_args()
    print(f"machine: {machine()}", flush=True)
    t0 = time.perf_counter()
    aco = bench_aco(args.seeds, args.iterations)
    pso = bench_pso(args.pso_seeds, 30, 30, 300)
    text = "\n".join(
        ["## Swarm core (bench/bench_core.py)", "", f"Machine: {machine()}.", ""]
        + aco + [""] + pso
        + ["", f"Total bench time {time.perf_counter() - t0:.0f} s.", ""]
    )
    Path(args.out).write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
