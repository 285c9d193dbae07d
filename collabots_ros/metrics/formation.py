"""Formation metrics of the paper's Table 1: ordering factor (Delta) and |V| = |sum v_i / N|.

Computed from ground truth by the world/measure side; robots never see these values.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi

# Table 1 of the paper: (ordering factor label, magnitude of average velocity |V|)
PAPER_TABLE1: tuple[tuple[str, float], ...] = (
    ("0.05", 0.9), ("0.10", 0.86), ("0.15", 0.81), ("0.20", 0.73), ("0.30", 0.62),
    ("0.35", 0.41), ("0.40", 0.001), (">0.40", 0.0),
)

# Bin [lo, hi) per label: edges halfway between the paper's labels; "0.40" is [0.375, 0.40] and
# ">0.40" is (0.40, 1] (read literally).
ORDERING_BINS: tuple[tuple[str, float, float], ...] = (
    ("0.05", 0.0, 0.075), ("0.10", 0.075, 0.125), ("0.15", 0.125, 0.175), ("0.20", 0.175, 0.25),
    ("0.30", 0.25, 0.325), ("0.35", 0.325, 0.375), ("0.40", 0.375, 0.40), (">0.40", 0.40, 1.0),
)


def _as_points(a: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one robot")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def ring_matches(
    positions: np.ndarray, center: tuple[float, float], radius: float, tolerance_r: float,
    tolerance_angle: float,
) -> np.ndarray:
    """Boolean (N,): robot i is on the ring (| |p_i - c| - R | <= tolerance_r) and both angular gaps
    to its ring neighbours (among on-ring robots, sorted by angle) are within tolerance_angle of the
    expected spacing 2*pi/N, N counting every robot given (off-ring ones too)."""
    pos = _as_points(positions, "positions")
    if not radius > 0:
        raise ValueError(f"radius must be > 0, got {radius}")
    if tolerance_r < 0 or tolerance_angle < 0:
        raise ValueError("tolerance_r and tolerance_angle must be >= 0")
    n = len(pos)
    rel = pos - np.asarray(center, dtype=float)
    on = np.abs(np.hypot(rel[:, 0], rel[:, 1]) - radius) <= tolerance_r
    match = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(on)
    if idx.size == 0:
        return match
    theta = np.arctan2(rel[idx, 1], rel[idx, 0])
    order = np.argsort(theta)
    th = theta[order]
    gap_next = (np.roll(th, -1) - th) % TWO_PI  # to the next robot counter-clockwise
    if idx.size == 1:
        gap_next[:] = TWO_PI  # alone on the ring: the whole circle on both sides
    gap_prev = np.roll(gap_next, 1)
    expected = TWO_PI / n
    ok = (np.abs(gap_next - expected) <= tolerance_angle) & (np.abs(gap_prev - expected) <= tolerance_angle)
    match[idx[order]] = ok
    return match


def ordering_factor(
    positions: np.ndarray, center: tuple[float, float], radius: float, tolerance_r: float,
    tolerance_angle: float,
) -> float:
    """Delta = (number of robots matching the desired ring topology) / N  (see ring_matches)."""
    m = ring_matches(positions, center, radius, tolerance_r, tolerance_angle)
    return float(m.sum()) / len(m)


def mean_velocity_magnitude(velocities: np.ndarray) -> float:
    """The paper's |V| with V = sum(v_i) / N."""
    v = _as_points(velocities, "velocities")
    return float(np.hypot(*v.mean(axis=0)))


def mean_speed(velocities: np.ndarray) -> float:
    """mean |v_i| (|V| is zero for a ring circling in place; this one is not)."""
    v = _as_points(velocities, "velocities")
    return float(np.hypot(v[:, 0], v[:, 1]).mean())


@dataclass
class TableRow:
    label: str
    lo: float
    hi: float
    n: int  # samples in the bin
    mean_v: float  # mean measured |V| (nan if the bin is empty)
    paper_v: float


def ordering_bin(delta: float) -> int:
    """Index into ORDERING_BINS: [lo, hi) bins, except "0.40" = [0.375, 0.40] and ">0.40" = (0.40, 1]."""
    if delta > 0.40:
        return len(ORDERING_BINS) - 1
    for k, (_, lo, hi) in enumerate(ORDERING_BINS[:-1]):
        if lo <= delta < hi or (hi == 0.40 and delta == hi):
            return k
    raise ValueError(f"ordering_bin: delta must be in [0, 1], got {delta}")


def ordering_table(samples: Iterable[tuple[float, float]]) -> list[TableRow]:
    """Mean |V| per ordering-factor bin of Table 1, from (Delta, |V|) samples."""
    sums = [0.0] * len(ORDERING_BINS)
    counts = [0] * len(ORDERING_BINS)
    for delta, v in samples:
        if not (0.0 <= delta <= 1.0) or not math.isfinite(v):
            raise ValueError(f"ordering_table: bad sample (delta={delta}, |V|={v})")
        k = ordering_bin(delta)
        sums[k] += v
        counts[k] += 1
    paper = dict(PAPER_TABLE1)
    return [
        TableRow(label, lo, hi, c, (s / c) if c else math.nan, paper[label])
        for (label, lo, hi), s, c in zip(ORDERING_BINS, sums, counts)
    ]


def format_table(rows: list[TableRow]) -> str:
    """Markdown table: bin, samples, measured mean |V|, paper |V|."""
    lines = ["| ordering factor (Δ) | bin | samples | mean |V| measured | |V| paper |", "|---|---|---|---|---|"]
    for r in rows:
        mv = "—" if math.isnan(r.mean_v) else f"{r.mean_v:.3f}"
        lines.append(f"| {r.label} | [{r.lo:.3f}, {r.hi:.3f}] | {r.n} | {mv} | {r.paper_v} |")
    return "\n".join(lines)
