"""ACO on public grid benchmark maps (Moving AI format): trail quality, convergence, CPU, ablation.

Run: python -m bench.bench_aco_maps [--quick] [--iterations 100] [--ants 10] [--jobs 2] [--ablation-pairs 10]
Per map: 10 start/goal pairs spread over the map's optimal lengths (from its .scen file in
bench/data/maps/), the greedy max-tau trail after the run against the optimum (within 5 %), the first
iteration from which it stays within 5 %, CPU time of one colony iteration against one run of the
core's own Dijkstra (TopologicalMap.shortest_path) on the same pair, and why ants failed. Then every
adaptation switched off in turn (ablation). Writes docs/_bench_aco_maps.md (tools/benchmarks_md.py puts it
into docs/benchmarks.md). `--make-scen` regenerates the spread-pair .scen files of maps that have none.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, machine
from collabots_ros.core.aco import ACOParams, AntColony
from collabots_ros.core.movingai import Scenario, read_map, read_scen, write_scen
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap

DATA = ROOT / "bench" / "data" / "maps"
MAPS = [  # (name, kind); 64x64 maps carry the CPU target
    ("maze-32-32-2", "maze"), ("maze-32-32-4", "maze"),
    ("room-32-32-4", "rooms"), ("room-64-64-8", "rooms"), ("room-64-64-16", "rooms"),
    ("random-32-32-10", "random"), ("random-64-64-10", "random"), ("random-64-64-20", "random"),
    ("den312d", "game"),
]
QUICK_MAPS = ["maze-32-32-2", "room-64-64-8", "random-64-64-10", "den312d"]
CASES: list[tuple[str, dict, dict]] = [  # (name, ACOParams overrides, PheromoneParams overrides)
    ("adapted (defaults)", {}, {}),
    ("no backtracking (ants die in dead ends)", {"backtrack": False}, {}),
    ("aging by path length (literal)", {"aging_hops": "length"}, {}),
    ("eta = 1/(w + h(j)) (no progress form)", {"progress_heuristic": False}, {}),
    ("no elitist deposit", {"elitist": False}, {}),
    ("no step cap", {"step_cap": 0.0}, {}),
    ("no shortcut local search", {"shortcut": False}, {}),
    ("no tube local search", {"tube": 0}, {}),
    ("no length bound", {"bound": 0.0}, {}),
    ("paper literal (all eight off)", {"literal": True}, {}),
    ("evaporation off", {}, {"evaporation": False}),
    ("limiting+smoothing off", {}, {"limiting": False}),
]
QUICK_CASES = ["adapted (defaults)", "no length bound", "paper literal (all eight off)"]


def scen_path(name: str) -> Path:
    own = DATA / f"{name}-random-1.scen"
    return own if own.is_file() else DATA / f"{name}-spread.scen"


def ablation_order(n: int) -> list[int]:
    """Pair indices for the ablation: longest, middle, shortest, then the rest spread."""
    out: list[int] = []
    for i in [n - 1, n // 2, 0] + list(np.round(np.linspace(0, n - 1, n)).astype(int)):
        if 0 <= i < n and int(i) not in out:
            out.append(int(i))
    return out


def spread_pairs(name: str, topomap: TopologicalMap, k: int = 10) -> list[Scenario]:
    """k scenarios at evenly spaced ranks of optimal length (shortest and longest included)."""
    scen = sorted(read_scen(scen_path(name)), key=lambda s: s.optimal)
    idx = np.unique(np.round(np.linspace(0, len(scen) - 1, k)).astype(int))
    return [scen[i] for i in idx]


def make_scen(name: str, seed: int = 0, k: int = 10) -> Path:
    """Spread pairs for a map without a .scen here: random free cells, optimal lengths by the core's
    Dijkstra, then k pairs at evenly spaced quantiles of length."""
    m = TopologicalMap.from_movingai(DATA / f"{name}.map")
    free = read_map(DATA / f"{name}.map")
    rng = np.random.default_rng(seed)
    cand = []
    for _ in range(400):
        a, b = (int(v) for v in rng.integers(m.n_places, size=2))
        _, d = m.shortest_path(a, b)
        if math.isfinite(d) and d > 0:
            cand.append((d, a, b))
    cand.sort()
    idx = np.unique(np.round(np.linspace(0, len(cand) - 1, k)).astype(int))
    out = []
    for i in idx:
        d, a, b = cand[i]
        (sx, sy), (gx, gy) = m.cell_of(a), m.cell_of(b)
        out.append(Scenario(int(d // 4), f"{name}.map", free.shape[1], free.shape[0], (sx, sy), (gx, gy), d))
    path = DATA / f"{name}-spread.scen"
    write_scen(path, out)
    return path


def converged_at(lengths: list[float], best: float, tol: float = 0.05) -> float:
    """First iteration from which the greedy trail stays within tol of the optimum (nan: never)."""
    k = len(lengths)
    while k > 0 and lengths[k - 1] <= best * (1 + tol):
        k -= 1
    return float(k) if k < len(lengths) else math.nan


def dijkstra_cpu(m: TopologicalMap, a: int, b: int, repeats: int = 5) -> tuple[float, float]:
    times, d = [], math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        _, d = m.shortest_path(a, b)
        times.append(time.process_time() - t0)
    return float(np.median(times)), d


_MAPS: dict[str, TopologicalMap] = {}


def run_pair(task: tuple) -> dict:
    """One colony run on one pair, and the core's Dijkstra on the same pair in the same process
    (so the CPU ratio is measured side by side)."""
    name, case, pair, a, b, optimum, ants, iterations, seed = task
    m = _MAPS.get(name)
    if m is None:
        m = _MAPS[name] = TopologicalMap.from_movingai(DATA / f"{name}.map")
        m.adjacency()  # the map's neighbour arrays, built once per map (not a colony cost)
    ao, po = next((ao, po) for c, ao, po in CASES if c == case)
    ap, pp = params_for(ao, po)
    dij, _ = dijkstra_cpu(m, a, b)
    colony = AntColony(m, PheromoneTable(pp), ap, np.random.default_rng(seed))
    t0 = time.process_time()
    result = colony.run(a, b, ants, iterations)
    cpu = (time.process_time() - t0) / max(iterations, 1)
    st = result.stats
    n = ants * len(st)
    return {
        "map": name, "case": case, "pair": pair,
        "ratio": result.trail_length / optimum,
        "best_ratio": result.best_length / optimum,
        "conv": converged_at([x.trail_length for x in st], optimum),
        "cpu": cpu, "dij": dij, "cost": cpu / dij if dij > 0 else math.nan,
        "arrived": sum(x.arrived for x in st) / n,
        "dead": sum(x.dead_ends for x in st) / n,
        "cap": sum(x.length_capped for x in st) / n,
        "bound": sum(x.bounded for x in st) / n,
        "max_tau": max((x.max_tau for x in st), default=math.nan),
    }


def sign_test(worse: int, better: int) -> float:
    """Two-sided exact sign test: the chance of a split at least this uneven if the case made no difference."""
    n, k = worse + better, min(worse, better)
    if n == 0:
        return 1.0
    return min(1.0, 2.0 * sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n)


def params_for(ao: dict, po: dict) -> tuple[ACOParams, PheromoneParams]:
    ao = dict(ao)
    ap = ACOParams.literal() if ao.pop("literal", False) else ACOParams(**ao)
    return ap, PheromoneParams(**po)


def nanmed(xs) -> float:
    xs = [x for x in xs if not math.isnan(x)]
    return float(np.median(xs)) if xs else math.nan


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 maps, 3 pairs, 3 cases (smoke run)")
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--ants", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ablation-pairs", type=int, default=10,
                    help="pairs per map for the ablation rows (longest, middle, shortest first; 10 = all)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (CPU time is measured per run in its worker)")
    ap.add_argument("--maps", default="", help="comma-separated map names (default: all); with it no docs are written")
    ap.add_argument("--cases", default="", help="comma-separated ablation case names to run besides the defaults")
    ap.add_argument("--make-scen", action="store_true", help="regenerate *-spread.scen for maps without a .scen")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_aco_maps.md"))
    ap.add_argument("--no-docs", action="store_true", help="print only, write nothing")
    args = ap.parse_args()
    if args.iterations < 1 or args.ants < 1 or args.jobs < 1 or args.ablation_pairs < 1:
        print("bench_aco_maps: --iterations, --ants, --jobs and --ablation-pairs must be >= 1", file=sys.stderr)
        return 2
    maps = [(n, k) for n, k in MAPS if not args.quick or n in QUICK_MAPS]
    cases = [c for c in CASES if not args.quick or c[0] in QUICK_CASES]
    if args.maps:
        want = args.maps.split(",")
        unknown = [n for n in want if n not in dict(MAPS)]
        if unknown:
            print(f"bench_aco_maps: unknown map(s) {', '.join(unknown)}", file=sys.stderr)
            return 2
        maps, args.no_docs = [(n, k) for n, k in maps if n in want], True
    if args.cases:
        want = args.cases.split(",")
        unknown = [c for c in want if c not in {c[0] for c in CASES}]
        if unknown:
            print(f"bench_aco_maps: unknown case(s) {', '.join(unknown)}", file=sys.stderr)
            return 2
        cases, args.no_docs = [cases[0]] + [c for c in cases[1:] if c[0] in want], True
    n_pairs = 3 if args.quick else 10
    if args.make_scen:
        for name, _ in MAPS:
            if not (DATA / f"{name}-random-1.scen").is_file():
                print(f"wrote {make_scen(name)}", flush=True)
    load0 = os.getloadavg()
    print(f"machine: {machine()}, numpy {np.__version__}; load {load0[0]:.2f}", flush=True)
    t_start = time.perf_counter()
    info, tasks = {}, []
    for name, kind in maps:
        m = TopologicalMap.from_movingai(DATA / f"{name}.map")
        pairs = spread_pairs(name, m)
        if args.quick:
            pairs = [pairs[0], pairs[len(pairs) // 2], pairs[-1]]
        jobs, mismatch = [], 0
        for s in pairs:
            a, b = m.place_at_cell(*s.start), m.place_at_cell(*s.goal)
            _, d = m.shortest_path(a, b)
            mismatch += abs(d - s.optimal) > 1e-6 * max(1.0, s.optimal)
            jobs.append((a, b, d))
        free = read_map(DATA / f"{name}.map")
        order = ablation_order(len(jobs))[:args.ablation_pairs]
        info[name] = {"kind": kind, "size": f"{free.shape[1]}x{free.shape[0]}", "places": m.n_places,
                      "opt": (min(j[2] for j in jobs), max(j[2] for j in jobs)), "mismatch": mismatch, "ablation": order}
        for ci, (case, _, _) in enumerate(cases):
            for i in (range(len(jobs)) if ci == 0 else order):
                tasks.append((name, case, i, *jobs[i], args.ants, args.iterations, args.seed + i))
    print(f"{len(tasks)} colony runs on {args.jobs} worker(s)", flush=True)
    results: list[dict] = []
    groups = {(t[0], t[1]): sum(1 for u in tasks if (u[0], u[1]) == (t[0], t[1])) for t in tasks}
    seen: dict[tuple[str, str], list[dict]] = {}
    if args.jobs > 1:
        import multiprocessing

        pool = multiprocessing.get_context("fork").Pool(args.jobs)
        it = pool.imap_unordered(run_pair, tasks)
    else:
        pool, it = None, map(run_pair, tasks)
    for r in it:
        results.append(r)
        key = (r["map"], r["case"])
        seen.setdefault(key, []).append(r)
        if len(seen[key]) == groups[key]:
            res = seen[key]
            print(f"  {key[0]:16s} {key[1]:42s} within 5%: {sum(x['ratio'] <= 1.05 for x in res)}/{len(res)}  "
                  f"conv {nanmed([x['conv'] for x in res]):5.1f}  it/Dijkstra {nanmed([x['cost'] for x in res]):5.2f}  "
                  f"({len(results)}/{len(tasks)} runs, {time.perf_counter() - t_start:.0f} s)", flush=True)
    if pool is not None:
        pool.close()
        pool.join()
    load1 = os.getloadavg()
    total = time.perf_counter() - t_start
    per_case = {c[0]: {n: sorted([r for r in results if r["case"] == c[0] and r["map"] == n], key=lambda r: r["pair"])
                       for n, _ in maps} for c in cases}
    lines = table(per_case, info, maps, cases, n_pairs, args, load0, load1, total)
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_docs and not args.quick:
        Path(args.out).write_text(text)
        print(f"wrote {args.out} (tools/benchmarks_md.py puts it into docs/benchmarks.md)")
    return 0


def table(per_case, info, maps, cases, n_pairs, args, load0, load1, total) -> list[str]:
    head = cases[0][0]
    lines = [
        "## ACO on public grid maps (bench/bench_aco_maps.py)",
        "",
        (f"Machine: {machine()}, numpy {np.__version__}; 1-min load {load0[0]:.1f} at the start, {load1[0]:.1f} at the end "
        f"(2 cores shared: CPU time is measured, not wall time); {args.jobs} worker(s). "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}."),
        "",
        (f"Maps: Moving AI MAPF benchmark grids (bench/data/maps/README.md), 8-connected, diagonals sqrt 2, "
        f"no corner cutting. {n_pairs} start/goal pairs per map at evenly spaced ranks of optimal length "
        f"(from the map's .scen), {args.ants} ants x {args.iterations} iterations, seed {args.seed}+pair, "
        "one default parameter set for every map. "
        "Within 5 %: the greedy max-tau trail after the last iteration (what a robot following the "
        "pheromone gets) against the optimum. Converged: first iteration from which that trail stays "
        "within 5 % (median over pairs that converge). CPU: one colony iteration (process time / "
        "iterations, stats included) over one run of the core's Dijkstra (`shortest_path`, stops at the "
        "goal, median of 5, in the same process just before) on the same pair; median over pairs. "
        "Ants: shares of all ant walks (arrived, died in a dead end, stopped by the move budget, ended by "
        "the length bound: path so far + straight line left >= bound x the best length)."),
        "",
        ("| map | kind | size | places | optimal lengths | within 5 % | trail / optimum (worst) "
        "| converged (median it.) | iteration CPU ms | Dijkstra CPU ms | iteration / Dijkstra | arrived "
        "| dead ends | length cap | bound |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, _ in maps:
        res, inf = per_case[head][name], info[name]
        ok = sum(r["ratio"] <= 1.05 for r in res)
        lines.append(
            f"| {name} | {inf['kind']} | {inf['size']} | {inf['places']} | {inf['opt'][0]:.1f}-{inf['opt'][1]:.1f} "
            f"| {ok}/{len(res)} | {max(r['ratio'] for r in res):.3f} | {nanmed([r['conv'] for r in res]):.1f} "
            f"| {1e3 * nanmed([r['cpu'] for r in res]):.2f} | {1e3 * nanmed([r['dij'] for r in res]):.2f} "
            f"| {nanmed([r['cost'] for r in res]):.2f} "
            f"| {np.mean([r['arrived'] for r in res]):.0%} | {np.mean([r['dead'] for r in res]):.0%} "
            f"| {np.mean([r['cap'] for r in res]):.0%} | {np.mean([r['bound'] for r in res]):.0%} |")
    bad = [n for n, _ in maps if info[n]["mismatch"]]
    lines += ["", "The core's Dijkstra matched the .scen optimal length on every pair." if not bad else
              f"Dijkstra differs from the .scen optimum on: {', '.join(bad)}.", ""]
    k_abl = len(next(iter(info.values()))["ablation"])
    lines += [
        (f"Ablation: each adaptation (or paper control) switched off alone, on {k_abl} pairs per map "
        "(same pairs and seeds as above). Per map: pairs within 5 %. Worse / better: pairs whose final trail "
        "is longer / shorter than with the defaults (same pair, same seed; equal ones left out), and the "
        "two-sided sign-test p of that split (small p: the switch makes a difference beyond chance)."),
        "",
        "| case | " + " | ".join(n for n, _ in maps) + " | total | trail / optimum (median, worst) "
        "| worse / better than defaults | sign-test p | converged (median it.) | iteration / Dijkstra |",
        "|---|" + "---|" * (len(maps) + 6),
    ]
    for case, _, _ in cases:
        cells, tot, allr, worse, better = [], 0, [], 0, 0
        for name, _ in maps:
            base = {r["pair"]: r for r in per_case[head][name]}
            res = [r for r in per_case[case][name] if r["pair"] in info[name]["ablation"]]
            ok = sum(r["ratio"] <= 1.05 for r in res)
            tot += ok
            allr += res
            for r in res:
                d = r["ratio"] - base[r["pair"]]["ratio"]
                worse += d > 1e-9
                better += d < -1e-9
            cells.append(f"{ok}/{len(res)}")
        lines.append(
            f"| {case} | " + " | ".join(cells) + f" | {tot}/{len(allr)} "
            f"| {nanmed([r['ratio'] for r in allr]):.3f}, {max(r['ratio'] for r in allr):.3f} "
            f"| {worse} / {better} | {sign_test(worse, better):.2g} "
            f"| {nanmed([r['conv'] for r in allr]):.1f} | {nanmed([r['cost'] for r in allr]):.2f} |")
    lines += ["", f"Total bench time {total:.0f} s wall."]
    return lines


if __name__ == "__main__":
    sys.exit(main())
