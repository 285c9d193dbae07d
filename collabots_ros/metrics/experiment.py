"""The ordering experiment's measurements over several runs: the paper's Table 1 pooled over the runs, and
the study of a desired ordering factor used as stopping target (pure: runs in, rows and text out)."""
from __future__ import annotations

import math
from collections.abc import Sequence

from collabots_ros.metrics.formation import ordering_table


def stopping_study(runs: Sequence[Sequence], targets: Sequence[float]) -> list[dict]:
    """For each desired ordering factor X: the first time each run reached Δ >= X, and |V| then.

    A run stopped at 'Δ >= X' is the same run up to that moment (the robots never see Δ), so one set of
    full-length runs answers every X. Each run is a sequence of samples with .t, .delta and .v_norm.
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
                     "median_time": median(times), "median_v": median(vs)})
    return rows


def median(xs: Sequence[float]) -> float:
    """The median; nan for no values (a target no run reached)."""
    if not xs:
        return math.nan
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


def ordering_report(runs: Sequence[Sequence], study: Sequence[dict]) -> str:
    """Table 1 pooled over every run's samples, then the stopping study, as printed by the experiment."""
    rows = ordering_table((s.delta, s.v_norm) for samples in runs for s in samples)
    lines = ["ordering factor (Δ) | samples | measured mean |V|/v_max | paper |V|"]
    for r in rows:
        mv = "   —  " if math.isnan(r.mean_v) else f"{r.mean_v:6.3f}"
        lines.append(f"{r.label:>19} | {r.n:7d} | {mv:>23} | {r.paper_v}")
    lines += ["", "stopping at a desired ordering factor (median over the runs that reached it):",
              "desired Δ | reached | median time [sim s] | median |V|/v_max then"]
    for row in study:
        lines.append(f"{row['target']:9.2f} | {row['reached']}/{row['runs']:<5} | {row['median_time']:19.1f} | "
                     f"{row['median_v']:.3f}")
    return "\n".join(lines)
