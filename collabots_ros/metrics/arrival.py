"""When robots reach the target area, from ground truth (the experiment's side; no robot reads it).

A robot has reached the target area the first time its true centre comes within `radius` of the
target's centre; the trails experiment uses the desired ring's radius plus its radial tolerance
(docs/trails.md), so a robot waiting on the perimeter counts as arrived, as one on the disc does.
"""
from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence


def arrival_times(trajectories: Mapping[int, Sequence[tuple]], center: tuple[float, float], radius: float
                  ) -> dict[int, float | None]:
    """Per robot, the first sample time (t, x, y, ...) within radius of center; None if never."""
    out: dict[int, float | None] = {}
    for rid, samples in trajectories.items():
        out[rid] = next((s[0] for s in samples if math.dist((s[1], s[2]), center) <= radius), None)
    return out


def time_to_count(arrivals: Mapping[int, float | None], count: int) -> float | None:
    """Sim time by which `count` robots had arrived; None if fewer ever did."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    times = sorted(t for t in arrivals.values() if t is not None)
    return times[count - 1] if len(times) >= count else None


def half_and_all(arrivals: Mapping[int, float | None], n: int) -> tuple[float | None, float | None]:
    """(time until N/2 robots arrived (rounded up), time until all N did)."""
    return time_to_count(arrivals, math.ceil(n / 2)), time_to_count(arrivals, n)


def censored_median(times: Iterable[float | None], horizon: float) -> tuple[float, int]:
    """Median over runs, a run that never got there counted at the horizon (a lower bound then);
    returns (median, runs that never got there)."""
    ts = list(times)
    if not ts:
        raise ValueError("no runs")
    missed = sum(t is None for t in ts)
    return statistics.median(horizon if t is None else t for t in ts), missed
