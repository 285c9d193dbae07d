"""metrics/heard.py: heard sets judged against ground-truth samples (bench/bench_neighbours.py's judgement).
Pure functions: no ROS."""
import math

import numpy as np
import pytest

from collabots_ros.metrics.heard import SUMMARY, judge, pair_bounds, tolerance


def test_pair_bounds_split_must_band_and_out_of_range():
    # 0-1 at 1.0 (well inside 1.5), 0-2 at 1.52 (in the band of tol 0.05), 1-3 at 1.6 (outside may)
    ids = [0, 1, 2, 3]
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.52], [1.0, 1.6]])
    must, may = pair_bounds([(ids, xy)], 1.5, 0.05)
    assert must == {0: {1}, 1: {0}, 2: {3}, 3: {2}}  # 2-3 are 1.0 apart
    assert may[0] == {1, 2} and may[2] == {0, 3} and 3 not in may[1]


def test_pair_bounds_take_every_sample_and_the_ids_of_each():
    a = ([5, 9], np.array([[0.0, 0.0], [3.0, 0.0]]))   # apart
    b = ([9, 5], np.array([[0.0, 0.0], [0.5, 0.0]]))   # together, ids in another order
    must, may = pair_bounds([a, b], 1.5, 0.01)
    assert must == {5: {9}, 9: {5}} and may == must


def test_judge_counts_missed_and_extra_senders():
    must = {0: {1, 2}, 1: {0}}
    may = {0: {1, 2, 3}, 1: {0, 4}}
    heard = {0: {1, 3, 7}, 1: {0, 4}, 2: set()}
    r = judge(heard, must, may)
    assert r["missed"] == {0: [2]}          # 0 never heard 2, which was well in range
    assert r["extra"] == {0: [7]}           # 7 was never within comm_range + tol of 0
    assert r["band_pairs"] == 2 and r["must_pairs"] == 3 and r["heard_pairs"] == 5 and r["robots"] == 3


def test_exact_when_heard_lies_between_must_and_may():
    r = judge({0: {1, 3}, 1: {0}}, {0: {1}, 1: {0}}, {0: {1, 3}, 1: {0}})
    assert not r["missed"] and not r["extra"]


def test_tolerance_grows_with_noise_speed_and_lag():
    assert tolerance(0.0, 0.0, 5.0, 0.3) == 0.0
    assert tolerance(0.2, 0.01, 5.0, 0.3) == pytest.approx(5 * math.sqrt(2) * 0.01 + 0.4 * 0.4)
    assert tolerance(0.2, 0.0, 5.0, 0.5) > tolerance(0.2, 0.0, 5.0, 0.3)


def test_summary_line_gives_id_delivered_and_heard():
    line = ("robot 12: delivered 340, out of range 55, rejected 0 (none), chirps held back unbacked 0, filter updates 0, "
            "timers made anew 0, heard [3, 7, 11]; pheromone: 4 edges, merged 2, duplicates 0, rejected 0")
    assert SUMMARY.findall(line) == [("12", "340", "3, 7, 11")]
    assert SUMMARY.findall(line.replace("[3, 7, 11]", "[]")) == [("12", "340", "")]
