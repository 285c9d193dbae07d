"""Results people would rather see than read: the time series as CSV and the paper's relation as a PNG."""
from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from collabots_ros.metrics.formation import ORDERING_BINS, PAPER_TABLE1, ordering_table

SERIES_FIELDS = ("t", "delta", "v_mag", "v_norm", "speed", "speed_norm", "n")


def write_series(samples: Sequence, path: Path) -> Path:
    from collabots_ros.atomic import atomic_open
    path = Path(path)
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SERIES_FIELDS)
        for s in samples:
            w.writerow([f"{getattr(s, k):.6g}" if k != "n" else s.n for k in SERIES_FIELDS])
    return path


def paper_points() -> tuple[list[float], list[float]]:
    """Table 1 as points; '>0.40' is drawn at the middle of its bin."""
    xs, ys = [], []
    for (label, v), (_, lo, hi) in zip(PAPER_TABLE1, ORDERING_BINS):
        xs.append(float(label) if label[0] != ">" else (lo + hi) / 2)
        ys.append(v)
    return xs, ys


def plot_series(samples: Sequence, path: Path, title: str = "") -> Path | None:
    """Δ(t) and |V|(t), and |V| against Δ beside the paper's Table 1."""
    if not samples:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [s.t for s in samples]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(t, [s.delta for s in samples], label="ordering factor Δ")
    ax1.plot(t, [s.v_norm for s in samples], label="|V| / v_max")
    ax1.plot(t, [s.speed_norm for s in samples], label="mean speed / v_max", alpha=0.6)
    ax1.set_xlabel("sim time [s]")
    ax1.set_ylim(-0.02, 1.05)
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(title or "run")
    plot_relation(ax2, [(s.delta, s.v_norm) for s in samples])
    return save_figure(fig, path)


def save_figure(fig, path: Path) -> Path:
    """Write a matplotlib figure as PNG (its folder made, atomically) and close it."""
    import matplotlib.pyplot as plt

    from collabots_ros.atomic import atomic_path
    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path


def plot_relation(ax, pairs: Sequence[tuple[float, float]], label: str = "measured (bin mean)") -> None:
    px, py = paper_points()
    ax.plot(px, py, "o-", color="k", label="paper, Table 1")
    rows = ordering_table(pairs)
    xs = [x for x, r in zip(px, rows) if r.n]
    ys = [r.mean_v for r in rows if r.n]
    if pairs:
        ax.scatter([d for d, _ in pairs], [v for _, v in pairs], s=4, alpha=0.25, color="tab:blue",
                   label="samples")
    ax.plot(xs, ys, "s-", color="tab:red", label=label)
    ax.set_xlabel("ordering factor Δ")
    ax.set_ylabel("|V| / v_max")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.05)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("|V| against Δ")


def plot_experiment(runs: Sequence[Sequence], study: Sequence[dict], path: Path) -> Path:
    """|V| against Δ over all runs beside Table 1, and the stopping study (time and |V| per desired Δ)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    # as metrics.experiment.table1: not the samples of the clock held at 0 while robots start
    pooled = [s for samples in runs for s in samples if s.t > 0]
    plot_relation(ax1, [(s.delta, s.v_norm) for s in pooled], label=f"|ΣV/N| / v_max, {len(runs)} runs (bin mean)")
    # the other reading of |V|, the mean speed, beside the paper's formula (docs/paper.md, Table 1)
    px, _ = paper_points()
    rows = ordering_table((s.delta, s.speed_norm) for s in pooled)
    ax1.plot([x for x, r in zip(px, rows) if r.n], [r.mean_v for r in rows if r.n], "^--", color="tab:green",
             label="mean speed / v_max (bin mean)")
    ax1.legend(loc="best", fontsize=8)
    xs = [r["target"] for r in study]
    ax2.plot(xs, [r["median_time"] for r in study], "o-", color="tab:blue", label="median time to reach")
    ax2.set_xlabel("desired ordering factor (stopping target)")
    ax2.set_ylabel("sim time [s]", color="tab:blue")
    ax3 = ax2.twinx()
    ax3.plot(xs, [r["median_v"] for r in study], "s--", color="tab:red", label="|V|/v_max when reached")
    ax3.set_ylabel("|V| / v_max", color="tab:red")
    ax2.set_title("stopping at a desired ordering factor")
    return save_figure(fig, path)


def plot_pattern(samples: Sequence, series: Sequence[tuple[float, float]], path: Path, label: str,
                 threshold: float | None = None, title: str = "") -> Path | None:
    """A plug-in's metric over time (metrics/patterns.py; decision: the fraction favouring the best area)
    beside the ordering factor Δ over time."""
    if not series:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot([t for t, _ in series], [v for _, v in series], label=label)
    if threshold is not None:
        ax1.axhline(threshold, color="grey", linestyle="--", linewidth=1, label=f"threshold {threshold:g}")
    ax1.set_xlabel("sim time [s]")
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(title or label)
    ax2.plot([s.t for s in samples], [s.delta for s in samples], label="ordering factor Δ", color="C1")
    ax2.set_xlabel("sim time [s]")
    ax2.set_ylim(-0.02, 1.05)
    ax2.legend(loc="best", fontsize=8)
    ax2.set_title("ordering factor (the paper's ring)")
    return save_figure(fig, path)
