"""The ordering experiment's measurements: the stopping study and the pooled report, by hand."""
import math
from types import SimpleNamespace

import pytest

from collabots_ros.metrics.experiment import median, ordering_report, stopping_study


def run(*points):
    return [SimpleNamespace(t=t, delta=d, v_norm=v) for t, d, v in points]


RUNS = [run((1.0, 0.1, 0.5), (2.0, 0.5, 0.3), (3.0, 0.9, 0.1)),
        run((1.0, 0.3, 0.4), (2.0, 0.45, 0.2), (3.0, 0.6, 0.15)),
        run((1.0, 0.0, 0.6), (2.0, 0.2, 0.5), (3.0, 0.4, 0.3))]


def test_stopping_study_first_hit_per_run_and_medians():
    rows = stopping_study(RUNS, [0.4, 0.8, 1.0])
    assert rows[0] == {"target": 0.4, "reached": 3, "runs": 3, "median_time": 2.0, "median_v": 0.3}
    # only the first run reaches 0.8 (at t=3, |V| 0.1)
    assert rows[1]["reached"] == 1 and rows[1]["median_time"] == 3.0 and rows[1]["median_v"] == 0.1
    assert rows[2]["reached"] == 0 and math.isnan(rows[2]["median_time"]) and math.isnan(rows[2]["median_v"])


def test_median_even_odd_empty():
    assert median([3.0, 1.0, 2.0]) == 2.0
    assert median([4.0, 1.0, 2.0, 3.0]) == pytest.approx(2.5)
    assert math.isnan(median([]))


def test_report_pools_every_run_and_lists_each_target():
    text = ordering_report(RUNS, stopping_study(RUNS, [0.4, 1.0]))
    lines = text.splitlines()
    assert lines[0].startswith("ordering factor (Δ) | samples")
    counts = [int(ln.split("|")[1]) for ln in lines[1:] if ln.count("|") == 3 and ln.split("|")[1].strip().isdigit()]
    assert sum(counts) == 9  # all nine samples of the three runs fall in some bin
    assert "     0.40 | 3/3     |" in text and "     1.00 | 0/3     |" in text
