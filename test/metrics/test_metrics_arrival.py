"""Arrival at the target area from ground truth, and the trails experiment's table and plot."""
import pytest

from collabots_ros.metrics.arrival import arrival_times, censored_median, half_and_all, time_to_count
from collabots_ros.metrics.trails_report import trails_table
from collabots_ros.viz.report import plot_trails


def test_arrival_is_the_first_sample_within_the_radius():
    traj = {0: [(0.0, 0.0, 0.0, 1), (1.0, 0.9, 0.0, 1), (2.0, 1.0, 0.0, 2)],
            1: [(0.0, 5.0, 5.0, 1), (3.0, 1.2, 0.0, 3)],
            2: [(0.0, 5.0, 5.0, 1)]}
    arr = arrival_times(traj, (1.0, 0.0), 0.25)
    assert arr == {0: 1.0, 1: 3.0, 2: None}
    assert half_and_all(arr, 3) == (3.0, None)  # N/2 of 3 rounds up to 2
    assert time_to_count(arr, 1) == 1.0
    with pytest.raises(ValueError):
        time_to_count(arr, 0)


def test_censored_median_counts_a_miss_at_the_horizon():
    assert censored_median([10.0, None, 30.0], 90.0) == (30.0, 1)
    assert censored_median([None, None, 5.0], 90.0) == (90.0, 2)
    with pytest.raises(ValueError):
        censored_median([], 1.0)


def run(scenario, condition, seed, half, every, arrivals=None):
    r = {"scenario": scenario, "condition": condition, "seed": seed, "half": half, "all": every}
    if arrivals is not None:
        r.update(arrivals=arrivals, robots=len(arrivals))
    return r


def test_table_and_plot(tmp_path):
    runs = [run("wall", "on", 1, 20.0, 40.0), run("wall", "on", 2, 22.0, 50.0),
            run("wall", "off", 1, 30.0, None, {"0": 10.0, "1": 30.0, "2": None}),
            run("wall", "off", 2, 35.0, None, {"0": None, "1": 35.0, "2": None})]
    table = trails_table(runs, 75.0)
    assert "| wall | on | 2 | 21.0 (20 22) | 45.0 (40 50) | - | - |" in table  # no arrivals recorded: not counted
    assert "| wall | off | 2 | 32.5 (30 35) | ≥ 75.0 (- -), 2 never | 1.55, - | 3 of 6 (2 1) |" in table
    png = plot_trails(runs, 75.0, tmp_path / "t.png")
    assert png.stat().st_size > 1000
    assert plot_trails([], 75.0, tmp_path / "none.png") is None


def test_ablation_table_pairs_each_condition_with_on_by_seed():
    from collabots_ros.metrics.trails_report import ablation_table

    def run(cond, seed, arrived):
        arrivals = {str(i): (10.0 + i if i < arrived else None) for i in range(6)}
        return {"scenario": "closing", "condition": cond, "seed": seed, "robots": 6, "half": None, "all": None,
                "arrivals": arrivals}
    runs = [run("on", s, 3) for s in range(1, 5)] + [run("beta0", 1, 2), run("beta0", 2, 3), run("beta0", 3, 1),
                                                      run("beta0", 4, 3)]
    table = ablation_table(runs, 240.0).splitlines()
    on = next(ln for ln in table if "| on |" in ln)
    beta0 = next(ln for ln in table if "| beta0 |" in ln)
    assert "3.00 [3.00, 3.00]" in on
    assert "2.25 [" in beta0 and "-0.75 [" in beta0 and "2 of 4" in beta0 and "0 / 2 (0.50)" in beta0
