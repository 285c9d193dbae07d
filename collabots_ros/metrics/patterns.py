"""The metrics of the classic swarm patterns, from ground truth (the measurement's side; no robot reads
them), each as its literature uses it:

  nearest_neighbour  dispersion: mean distance from each robot to its nearest other (m)
  largest_cluster    aggregation: fraction of robots in the largest cluster (robots within LINK m of one
                     another, transitively)
  polarisation       flocking: |sum of unit heading vectors| / N (1: all one way, ~0: disordered)
  coverage           random walk: fraction of the arena's CELL m cells any robot's centre has been in
  decision           collective decision: time to consensus (every robot favours the same target area) and
                     its accuracy (1 if that is the best area, the one with the brightest light, else 0)

A plug-in names its metric (Plugin.metric); PatternMeter keeps its time series. A run's value is the mean
over its last FINAL_WINDOW sim s (coverage: at its end; decision: the time to consensus).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LINK = 0.3  # m, centre to centre: two robots this close are in one cluster (bodies of 0.08 m radius)
CELL = 0.5  # m, coverage cells
FINAL_WINDOW = 5.0  # sim s
# name -> (what it is, its unit, the documented threshold a run of the shipped example reaches, and whether
# a run must reach at least (True) or at most (False) it); the thresholds are docs/behaviours.md's
METRICS = {
    "nearest_neighbour": ("mean nearest-neighbour distance", "m", 0.9, True),
    "largest_cluster": ("fraction of robots in the largest cluster", "", 0.75, True),
    "polarisation": ("polarisation order parameter", "", 0.8, True),
    "coverage": ("fraction of the arena's cells visited", "", 0.35, True),
    "decision": ("time to consensus", "s", 60.0, False),
}


def nearest_neighbour(xy: np.ndarray) -> float:
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return math.nan
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    np.fill_diagonal(d, np.inf)
    return float(d.min(axis=1).mean())


def largest_cluster(xy: np.ndarray, link: float = LINK) -> float:
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    if n == 0:
        return math.nan
    near = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1]) <= link
    seen, best = np.zeros(n, dtype=bool), 0
    for i in range(n):
        if seen[i]:
            continue
        stack, size = [i], 0
        seen[i] = True
        while stack:
            j = stack.pop()
            size += 1
            for k in np.flatnonzero(near[j] & ~seen):
                seen[k] = True
                stack.append(int(k))
        best = max(best, size)
    return best / n


def polarisation(yaw: np.ndarray) -> float:
    yaw = np.asarray(yaw, dtype=float)
    if len(yaw) == 0:
        return math.nan
    return float(math.hypot(np.cos(yaw).mean(), np.sin(yaw).mean()))


@dataclass
class PatternMeter:
    """The time series of one metric. arena: (width, height) for coverage; targets: (x, y, light intensity)
    of the target areas for decision."""

    metric: str
    arena: tuple[float, float] = (6.0, 6.0)
    targets: list[tuple[float, float, float]] = field(default_factory=list)
    series: list[tuple[float, float]] = field(default_factory=list)  # (t, value); decision: fraction on the best
    consensus_at: float | None = None
    consensus_on: int | None = None  # index into targets
    _cells: set[tuple[int, int]] = field(default_factory=set)

    def __post_init__(self) -> None:
        if self.metric not in METRICS:
            raise ValueError(f"unknown metric {self.metric!r} (one of {', '.join(METRICS)})")

    @property
    def best(self) -> int:
        return max(range(len(self.targets)), key=lambda k: self.targets[k][2]) if self.targets else -1

    def opinion(self, x: float, y: float) -> int | None:
        """The target area an advertised (target_x, target_y) names: the nearest one."""
        if not (self.targets and math.isfinite(x) and math.isfinite(y)):
            return None
        return min(range(len(self.targets)), key=lambda k: math.dist((x, y), self.targets[k][:2]))

    def add(self, t: float, xy: np.ndarray, yaw: np.ndarray, opinions: dict[int, int | None] | None = None,
            robots: list[int] | None = None) -> float:
        """One ground-truth sample; opinions: robot -> target index it favours (decision), over `robots`."""
        m = self.metric
        if m == "nearest_neighbour":
            v = nearest_neighbour(xy)
        elif m == "largest_cluster":
            v = largest_cluster(xy)
        elif m == "polarisation":
            v = polarisation(yaw)
        elif m == "coverage":
            w, h = self.arena
            for x, y in np.asarray(xy, dtype=float):
                if 0 <= x < w and 0 <= y < h:
                    self._cells.add((int(x // CELL), int(y // CELL)))
            v = len(self._cells) / (math.ceil(w / CELL) * math.ceil(h / CELL))
        else:
            ops = [(opinions or {}).get(r) for r in (robots or [])]
            v = (sum(o == self.best for o in ops) / len(ops)) if ops else math.nan
            if ops and None not in ops and len(set(ops)) == 1:
                if self.consensus_at is None:
                    self.consensus_at, self.consensus_on = t, ops[0]
            else:
                self.consensus_at = self.consensus_on = None  # not (or no longer) all one way
        self.series.append((float(t), float(v)))
        return v

    def value(self) -> float | None:
        """The run's value: the mean over the last FINAL_WINDOW s (coverage: at the end; decision: the time to
        consensus)."""
        if self.metric == "decision":
            return self.consensus_at
        if self.metric == "coverage":
            return self.series[-1][1] if self.series else None
        if not self.series:
            return None
        t_end = self.series[-1][0]
        vals = [v for t, v in self.series if t >= t_end - FINAL_WINDOW and math.isfinite(v)]
        return float(np.mean(vals)) if vals else None

    def summary(self) -> dict:
        what, unit, threshold, at_least = METRICS[self.metric]
        v = self.value()
        out = {"metric": self.metric, "what": what, "unit": unit, "value": v, "threshold": threshold,
               "reached": v is not None and (v >= threshold if at_least else v <= threshold)}
        if self.metric == "decision":
            out["accuracy"] = None if self.consensus_on is None else float(self.consensus_on == self.best)
            out["best_fraction"] = self.series[-1][1] if self.series else None
            out["reached"] = out["reached"] and out["accuracy"] == 1.0
        return out

    def line(self) -> str:
        s = self.summary()
        if self.metric == "decision":
            if s["value"] is None:
                return (f"decision: no consensus (fraction favouring the best area at the end "
                        f"{s['best_fraction'] if s['best_fraction'] is not None else math.nan:.2f})")
            return (f"decision: consensus at sim {s['value']:.1f} s on area {self.consensus_on} "
                    f"({'the best' if s['accuracy'] == 1.0 else 'not the best'}; accuracy {s['accuracy']:.0f})")
        v = "n/a" if s["value"] is None else f"{s['value']:.3f}{(' ' + s['unit']) if s['unit'] else ''}"
        when = "at the end" if self.metric == "coverage" else f"mean over the last {FINAL_WINDOW:g} sim s"
        return f"{self.metric}: {s['what']} {v} ({when})"
