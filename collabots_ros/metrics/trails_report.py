"""The trails experiment's tables (collabots experiment trails): per scenario and condition, the median time until
N/2 and until all robots reached the target area, with each run's times (its plot: viz/report.plot_trails)."""
from __future__ import annotations

import math
from collections.abc import Sequence

from collabots_ros.metrics.arrival import censored_median


def by_condition(runs: Sequence[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = {}
    for r in runs:
        out.setdefault((r["scenario"], r["condition"]), []).append(r)
    return out


def _cell(times: list, horizon: float) -> str:
    med, missed = censored_median(times, horizon)
    each = " ".join("-" if t is None else f"{t:.0f}" for t in times)
    bound = "≥ " if missed * 2 >= len(times) else ""  # the median itself is a run that never got there
    return f"{bound}{med:.1f} ({each})" + (f", {missed} never" if missed else "")


def _ratio(times: list, base: list, horizon: float) -> str:
    """median(times) / median(base), '-' where either median is a run that never got there (a bound)."""
    (c, cm), (b, bm) = censored_median(times, horizon), censored_median(base, horizon)
    if cm * 2 >= len(times) or bm * 2 >= len(base) or b <= 0:
        return "-"
    return f"{c / b:.2f}"


def _reached(rs: Sequence[dict]) -> str:
    """Robots that reached the target area by the horizon: the total of all runs' robots, and each run's count."""
    if any("arrivals" not in r for r in rs):
        return "-"
    got = [sum(t is not None for t in r["arrivals"].values()) for r in rs]
    return f"{sum(got)} of {sum(r['robots'] for r in rs)} ({' '.join(map(str, got))})"


def trails_table(runs: Sequence[dict], horizon: float) -> str:
    """Markdown: scenario, condition, seeds, N/2 and all medians (each run), both as a ratio to 'on', and
    how many robots got there by the horizon."""
    lines = [("| scenario | condition | runs | N/2 reached, median s (each seed) | all reached, median s (each seed) "
              "| N/2, all: condition / on | robots there by the horizon (each seed) |"),
             "|---|---|---|---|---|---|---|"]
    groups = by_condition(runs)
    for (scenario, condition), rs in groups.items():
        rs = sorted(rs, key=lambda r: r["seed"])
        half = [r["half"] for r in rs]
        every = [r["all"] for r in rs]
        ratio = "-"
        base = groups.get((scenario, "on"))
        if base and condition != "on":
            ratio = (f"{_ratio(half, [r['half'] for r in base], horizon)}, "
                     f"{_ratio(every, [r['all'] for r in base], horizon)}")
        lines.append(f"| {scenario} | {condition} | {len(rs)} | {_cell(half, horizon)} | {_cell(every, horizon)} "
                     f"| {ratio} | {_reached(rs)} |")
    lines.append(f"\nA run that never got there is counted at the horizon ({horizon:g} sim s): such a median is a "
                 "lower bound (≥), and no ratio is given for it; '-' marks those runs.")
    return "\n".join(lines)


def _arrived(r: dict) -> int:
    return sum(t is not None for t in r["arrivals"].values())


def _mean_ci(xs: Sequence[float], reps: int = 10_000) -> tuple[float, float, float]:
    """Mean and a 95 % bootstrap interval (percentile, a fixed seed: the same table from the same runs)."""
    import numpy as np
    a = np.asarray(xs, dtype=float)
    if len(a) == 0:
        return math.nan, math.nan, math.nan
    means = np.random.default_rng(0).choice(a, size=(reps, len(a)), replace=True).mean(axis=1)
    return float(a.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def _sign_p(better: int, worse: int) -> float:
    """Two-sided sign test over the seeds that differ."""
    n = better + worse
    if n == 0:
        return 1.0
    k = min(better, worse)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2**n)


def ablation_table(runs: Sequence[dict], horizon: float) -> str:
    """Markdown: each condition against 'on' on the same seeds (lockstep: a seed is one run, so the pairs differ
    only by the condition): robots there by the horizon per run (mean, 95 % bootstrap interval), the paired
    difference condition - on (mean, interval), the seeds whose arrivals differ at all, and a sign test."""
    lines = ["| scenario | condition | seeds | robots there by the horizon, per run: mean [95 % CI] | "
             "paired difference to on: mean [95 % CI] | seeds with any arrival different | more / fewer than on "
             "(sign test p) |", "|---|---|---|---|---|---|---|"]
    groups = by_condition(runs)
    for (scenario, condition), rs in groups.items():
        base = {r["seed"]: r for r in groups.get((scenario, "on"), [])}
        rs = sorted(rs, key=lambda r: r["seed"])
        m, lo, hi = _mean_ci([_arrived(r) for r in rs])
        if condition == "on" or not base:
            lines.append(f"| {scenario} | {condition} | {len(rs)} | {m:.2f} [{lo:.2f}, {hi:.2f}] | - | - | - |")
            continue
        pairs = [(r, base[r["seed"]]) for r in rs if r["seed"] in base]
        d = [_arrived(r) - _arrived(b) for r, b in pairs]
        dm, dlo, dhi = _mean_ci(d)
        differ = sum(r["arrivals"] != b["arrivals"] for r, b in pairs)
        more, fewer = sum(x > 0 for x in d), sum(x < 0 for x in d)
        lines.append(f"| {scenario} | {condition} | {len(rs)} | {m:.2f} [{lo:.2f}, {hi:.2f}] | {dm:+.2f} "
                     f"[{dlo:+.2f}, {dhi:+.2f}] | {differ} of {len(pairs)} | {more} / {fewer} "
                     f"({_sign_p(more, fewer):.2f}) |")
    return "\n".join(lines)
