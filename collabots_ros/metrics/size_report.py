"""Swarm size against what the swarm does (the experiment's side): per robot count, over its seeds, whether
and when the perimeter formed, the ordering factor reached, when the first robot found the target area,
and the swarm messages each robot published per sim second (the world's lockstep counts). Pure: it reads
the runs' result.json values; `collabots experiment size` runs them.
"""
from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import dataclass

from collabots_ros.metrics.arrival import censored_median


@dataclass
class SizeRow:
    robots: int
    runs: int
    formed: int
    formed_at: float  # median sim s, a run that did not form counted at its horizon (then a lower bound)
    max_delta: float  # median over the runs of each run's highest ordering factor
    first_on_target: float | None  # median sim s over the runs where a robot found the target area
    messages: float  # median swarm messages (states, chirps, deposits) per robot per sim s
    chirps: float  # of those, chirps
    deposits: float  # and deposits
    wall_per_sim: float  # median wall s per sim s (the machine's speed, not the swarm's)


def per_robot_rates(res: dict) -> tuple[float, float, float]:
    """(all, chirps, deposits) swarm messages per robot per sim s of one run's result.json; NaN if unknown."""
    sent, n, t = res.get("messages_sent") or {}, res.get("robots") or 0, res.get("sim_time") or 0.0
    if not sent or n <= 0 or t <= 0:
        return float("nan"), float("nan"), float("nan")
    scale = 1.0 / (n * t)
    return (sum(sent.values()) * scale, sent.get("chirps", 0) * scale, sent.get("deposits", 0) * scale)


def size_rows(runs: dict[int, Sequence[dict]], horizon: float) -> list[SizeRow]:
    """One row per robot count: runs maps it to its runs' result.json dicts."""
    rows = []
    for n in sorted(runs):
        rs = list(runs[n])
        if not rs:
            continue
        formed_at, missed = censored_median([r.get("formed_at") for r in rs], horizon)
        found = [r["first_on_target"] for r in rs if r.get("first_on_target") is not None]
        rates = [per_robot_rates(r) for r in rs]
        walls = [r["wall_time"] / r["sim_time"] for r in rs if r.get("sim_time")]
        rows.append(SizeRow(
            robots=n, runs=len(rs), formed=len(rs) - missed, formed_at=formed_at,
            max_delta=statistics.median(r.get("max_delta", 0.0) for r in rs),
            first_on_target=statistics.median(found) if found else None,
            messages=statistics.median(x[0] for x in rates), chirps=statistics.median(x[1] for x in rates),
            deposits=statistics.median(x[2] for x in rates),
            wall_per_sim=statistics.median(walls) if walls else float("nan")))
    return rows


def size_markdown(rows: Sequence[SizeRow], horizon: float) -> str:
    lines = ["| robots | runs | formed | formation time, median (sim s) | max Δ, median | first on target, median "
             "(sim s) | messages per robot per sim s (chirps, deposits) | wall s per sim s (with start-up) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ft = f"{r.formed_at:.1f}" + (f" (≥; {r.runs - r.formed} not by {horizon:g})" if r.formed < r.runs else "")
        fot = f"{r.first_on_target:.1f}" if r.first_on_target is not None else "—"
        lines.append(f"| {r.robots} | {r.runs} | {r.formed} | {ft} | {r.max_delta:.2f} | {fot} | "
                     f"{r.messages:.2f} ({r.chirps:.2f}, {r.deposits:.2f}) | {r.wall_per_sim:.2f} |")
    return "\n".join(lines)
