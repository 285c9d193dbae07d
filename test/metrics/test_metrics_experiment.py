"""The ordering experiment's measurements: Table 1 with both readings of |V|, the stopping study and the
pooled report, by hand."""
import math
from types import SimpleNamespace

import pytest

from collabots_ros.metrics.experiment import (
    bin_range,
    median,
    ordering_report,
    read_series,
    reading_error,
    stopping_study,
    table1,
    table1_markdown,
    table1_text,
)
from collabots_ros.metrics.experiment import write_series


def run(*points):
    """Samples (t, Δ, |ΣV/N|/v_max[, mean speed/v_max]); the speed defaults to twice |V|."""
    return [SimpleNamespace(t=p[0], delta=p[1], v_norm=p[2], speed_norm=p[3] if len(p) > 3 else 2 * p[2])
            for p in points]


def test_table1_leaves_out_the_held_clock():
    # the world holds sim time at 0 while robot processes start: those samples are not the experiment's
    rows = table1([run((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (0.2, 0.0, 0.5, 0.8))])
    assert rows[0].n == 1 and rows[0].v_norm == pytest.approx(0.5) and rows[0].speed_norm == pytest.approx(0.8)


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


def test_table1_bins_twenty_robots_steps_into_every_bin():
    # with 20 robots Δ moves in steps of 0.05: k = 0..8 fill the seven bins up to "0.40", 9.. the last
    samples = run(*[(1.0 + k, k / 20, 0.1) for k in range(21)])
    rows = table1([samples])
    assert [r.label for r in rows] == ["0.05", "0.10", "0.15", "0.20", "0.30", "0.35", "0.40", ">0.40"]
    # 0 and 1/20 -> "0.05"; 2 -> "0.10"; 3 -> "0.15"; 4 -> "0.20"; 5, 6 -> "0.30"; 7 -> "0.35"; 8 -> "0.40"
    assert [r.n for r in rows] == [2, 1, 1, 1, 2, 1, 1, 12]
    assert all(r.runs == 1 for r in rows)


def test_table1_bin_edges():
    edges = [0.0, 0.074999, 0.075, 0.125, 0.175, 0.25, 0.325, 0.375, 0.40, 0.400001, 1.0]
    rows = table1([run(*[(1.0, d, 0.0) for d in edges])])
    assert [r.n for r in rows] == [2, 1, 1, 1, 1, 1, 2, 2]
    assert [bin_range(r) for r in rows][-2:] == ["[0.375, 0.400]", "(0.400, 1.000]"]
    assert bin_range(rows[0]) == "[0.000, 0.075)"


def test_table1_both_readings_differ_for_robots_crossing_each_other():
    # two robots at v_max in opposite directions: |ΣV/N| = 0, mean speed = 1 (the two readings of |V|)
    a = run((0.2, 0.05, 0.0, 1.0), (0.4, 0.0, 0.2, 0.8))
    b = run((0.2, 0.9, 0.002, 0.004))
    rows = table1([a, b])
    low, top = rows[0], rows[-1]
    assert low.n == 2 and low.runs == 1
    assert low.v_norm == pytest.approx(0.1) and low.speed_norm == pytest.approx(0.9)
    assert low.diff("v_norm") == pytest.approx(0.1 - 0.9) and low.diff("speed_norm") == pytest.approx(0.0)
    assert top.n == 1 and top.v_norm == pytest.approx(0.002) and top.speed_norm == pytest.approx(0.004)
    empty = rows[3]
    assert empty.n == 0 and empty.runs == 0 and math.isnan(empty.v_norm) and math.isnan(empty.diff("speed_norm"))


def test_reading_error_over_filled_bins_only():
    rows = table1([run((0.2, 0.05, 0.0, 1.0), (0.4, 0.0, 0.2, 0.8), (0.6, 0.9, 0.002, 0.004))])
    ev, es = reading_error(rows, "v_norm"), reading_error(rows, "speed_norm")
    assert ev["bins"] == es["bins"] == 2
    assert ev["mean_abs"] == pytest.approx((0.8 + 0.002) / 2) and ev["max_abs"] == pytest.approx(0.8)
    assert es["mean_abs"] == pytest.approx((0.0 + 0.004) / 2) and es["max_abs"] == pytest.approx(0.004)
    assert math.isnan(reading_error(table1([]), "v_norm")["mean_abs"])


@pytest.mark.parametrize("bad", [(1.0, 1.5, 0.1, 0.1), (1.0, -0.1, 0.1, 0.1), (1.0, 0.5, math.nan, 0.1),
                                 (1.0, 0.5, 0.1, math.inf)])
def test_table1_rejects_bad_samples(bad):
    with pytest.raises(ValueError, match="table1"):
        table1([run(bad)])


def test_table1_text_and_markdown_columns():
    rows = table1(RUNS)
    text = table1_text(rows)
    lines = text.splitlines()
    assert lines[0].startswith("ordering factor (Δ) | samples | runs | |ΣV/N|/v_max | mean speed/v_max")
    body = [ln.split("|") for ln in lines[1:9]]
    assert sum(int(c[1]) for c in body) == 9  # every sample of the three runs falls in some bin
    first = body[0]  # "0.05": Δ 0.0 (|V| 0.6, speed 1.2)
    assert first[0].strip() == "0.05" and float(first[3]) == 0.6 and float(first[4]) == 1.2
    assert float(first[6]) == pytest.approx(0.6 - 0.9) and float(first[7]) == pytest.approx(1.2 - 0.9)
    assert "mean |measured - paper|" in lines[9] and "mean |measured - paper|" in lines[10]
    md = table1_markdown(rows).splitlines()
    assert len(md) == 2 + 8 and md[2].startswith("| 0.05 | [0.000, 0.075) | 1 | 1 | 0.600 | 1.200 | 0.9 |")
    assert "| — |" in md[4]  # the "0.15" bin has no sample


def test_report_pools_every_run_and_lists_each_target():
    text = ordering_report(RUNS, stopping_study(RUNS, [0.4, 1.0]))
    assert text.splitlines()[0].startswith("ordering factor (Δ) | samples")
    assert "     0.40 | 3/3     |" in text and "     1.00 | 0/3     |" in text


def test_read_series_round_trip(tmp_path):
    samples = [SimpleNamespace(t=0.2 * k, delta=k / 20, v_mag=0.01 * k, v_norm=0.05 * k, speed=0.1,
                               speed_norm=0.5, n=20) for k in range(5)]
    back = read_series(write_series(samples, tmp_path / "series.csv"))
    assert [v for s in back for v in (s.t, s.delta, s.v_norm, s.speed_norm)] == pytest.approx(
        [v for s in samples for v in (s.t, s.delta, s.v_norm, s.speed_norm)])
    (tmp_path / "bad.csv").write_text("t,delta\n1,0.5\n")
    with pytest.raises(ValueError, match="not a series.csv"):
        read_series(tmp_path / "bad.csv")
