"""The ordering experiment's measurements over several runs: the paper's Table 1 pooled over the runs with
both readings of |V|, and the study of a desired ordering factor used as stopping target (pure: runs in,
rows and text out).

A run is a sequence of samples with .t, .delta, .v_norm (|sum v_i / N| / v_max, the paper's formula) and
.speed_norm (mean |v_i| / v_max), as metrics.measurement.Sample has them and series.csv stores them.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from collabots_ros.metrics.formation import ORDERING_BINS, PAPER_TABLE1, ordering_bin

READINGS = ("v_norm", "speed_norm")  # the paper's vector |V|, and the mean speed


@dataclass(frozen=True)
class Table1Row:
    """One Table 1 bin pooled over runs: both readings of |V| against the paper's figure."""
    label: str
    lo: float
    hi: float
    n: int             # samples in the bin, all runs
    runs: int          # runs with at least one sample in it
    v_norm: float      # mean |sum v_i / N| / v_max (nan: no samples)
    speed_norm: float  # mean of mean |v_i| / v_max (nan: no samples)
    paper: float

    def diff(self, reading: str) -> float:
        """measured - paper for one reading (nan for an empty bin)."""
        return getattr(self, reading) - self.paper


def table1(runs: Sequence[Sequence]) -> list[Table1Row]:
    """Table 1 pooled over every sample of every run, |V| read both ways, samples and runs per bin.

    Samples at sim time 0 are left out: the world holds its clock there until every robot is up, so they
    show robots that are not running yet (dozens of them in a 20-robot run, all with |V| = 0).
    """
    k_bins = len(ORDERING_BINS)
    n = [0] * k_bins
    sums = {r: [0.0] * k_bins for r in READINGS}
    runs_in = [0] * k_bins
    for samples in runs:
        seen = set()
        for s in samples:
            if s.t <= 0.0:
                continue
            values = [getattr(s, r) for r in READINGS]
            if not (0.0 <= s.delta <= 1.0) or not all(math.isfinite(v) for v in values):
                raise ValueError(f"table1: bad sample (delta={s.delta}, readings={values})")
            k = ordering_bin(s.delta)
            n[k] += 1
            seen.add(k)
            for r, v in zip(READINGS, values):
                sums[r][k] += v
        for k in seen:
            runs_in[k] += 1
    paper = dict(PAPER_TABLE1)
    return [Table1Row(label, lo, hi, n[k], runs_in[k],
                      *[(sums[r][k] / n[k]) if n[k] else math.nan for r in READINGS], paper[label])
            for k, (label, lo, hi) in enumerate(ORDERING_BINS)]


def reading_error(rows: Sequence[Table1Row], reading: str) -> dict:
    """How far one reading is from Table 1 over the filled bins: mean and largest |measured - paper|."""
    diffs = [abs(r.diff(reading)) for r in rows if r.n]
    return {"bins": len(diffs), "mean_abs": sum(diffs) / len(diffs) if diffs else math.nan,
            "max_abs": max(diffs, default=math.nan)}


SERIES_FIELDS = ("t", "delta", "v_mag", "v_norm", "speed", "speed_norm", "n")


def write_series(samples: Sequence, path: Path) -> Path:
    """A run's samples (metrics/measurement.Sample) as series.csv, written whole."""
    from collabots_ros.atomic import atomic_open
    path = Path(path)
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SERIES_FIELDS)
        for s in samples:
            w.writerow([f"{getattr(s, k):.6g}" if k != "n" else s.n for k in SERIES_FIELDS])
    return path


def read_series(path: Path) -> list[SimpleNamespace]:
    """A run's samples back from its series.csv (write_series), for re-reporting finished runs."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    try:
        return [SimpleNamespace(t=float(r["t"]), delta=float(r["delta"]), v_norm=float(r["v_norm"]),
                                speed_norm=float(r["speed_norm"])) for r in rows]
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: not a series.csv with t, delta, v_norm, speed_norm ({e})") from None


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


def table1_text(rows: Sequence[Table1Row]) -> str:
    """Table 1 with samples per bin, both readings of |V| and their differences from the paper."""
    lines = [("ordering factor (Δ) | samples | runs | |ΣV/N|/v_max | mean speed/v_max | paper |V| "
              "| Δ |ΣV/N| - paper | Δ speed - paper")]

    def f(x: float, sign: str = "") -> str:
        return "   —  " if math.isnan(x) else f"{x:{sign}6.3f}"
    for r in rows:
        lines.append(f"{r.label:>19} | {r.n:7d} | {r.runs:4d} | {f(r.v_norm):>12} | {f(r.speed_norm):>16} | "
                     f"{r.paper:9.3f} | {f(r.diff('v_norm'), '+'):>16} | {f(r.diff('speed_norm'), '+'):>15}")
    for reading, name in zip(READINGS, ("|ΣV/N|/v_max (the paper's formula)", "mean speed/v_max")):
        e = reading_error(rows, reading)
        lines.append(f"{name}: mean |measured - paper| {e['mean_abs']:.3f}, largest {e['max_abs']:.3f} "
                     f"over {e['bins']} filled bins")
    return "\n".join(lines)


def bin_range(row: Table1Row) -> str:
    """A bin as an interval, as formation.ordering_bin closes it: [lo, hi), "0.40" [lo, hi], ">0.40" (lo, hi]."""
    left = "(" if row.label.startswith(">") else "["
    right = "]" if row.hi >= 0.40 else ")"
    return f"{left}{row.lo:.3f}, {row.hi:.3f}{right}"


def table1_markdown(rows: Sequence[Table1Row]) -> str:
    """The same table in Markdown, for docs/."""
    def f(x: float, sign: str = "") -> str:
        return "—" if math.isnan(x) else f"{x:{sign}.3f}"
    lines = [("| Δ bin | range | samples | runs | \\|ΣV/N\\|/v_max | mean speed/v_max | paper \\|V\\| "
              "| \\|ΣV/N\\| − paper | speed − paper |"), "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.label} | {bin_range(r)} | {r.n} | {r.runs} "
                     f"| {f(r.v_norm)} | {f(r.speed_norm)} | {r.paper:g} | {f(r.diff('v_norm'), '+')} "
                     f"| {f(r.diff('speed_norm'), '+')} |")
    return "\n".join(lines)


def ordering_report(runs: Sequence[Sequence], study: Sequence[dict]) -> str:
    """Table 1 pooled over every run's samples, then the stopping study, as printed by the experiment."""
    lines = [table1_text(table1(runs)),
             "", "stopping at a desired ordering factor (median over the runs that reached it):",
             "desired Δ | reached | median time [sim s] | median |V|/v_max then"]
    for row in study:
        lines.append(f"{row['target']:9.2f} | {row['reached']}/{row['runs']:<5} | {row['median_time']:19.1f} | "
                     f"{row['median_v']:.3f}")
    return "\n".join(lines)
