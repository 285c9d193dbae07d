"""bench/bench_neighbours.py's judgement of heard sets against ground-truth samples. Pure functions: no ROS."""
import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import bench_neighbours as bn


def test_pair_bounds_split_must_band_and_out_of_range():
    # 0-1 at 1.0 (well inside 1.5), 0-2 at 1.52 (in the band of tol 0.05), 1-3 at 1.6 (outside may)
    ids = [0, 1, 2, 3]
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.52], [1.0, 1.6]])
    must, may = bn.pair_bounds([(ids, xy)], 1.5, 0.05)
    assert must == {0: {1}, 1: {0}, 2: {3}, 3: {2}}  # 2-3 are 1.0 apart
    assert may[0] == {1, 2} and may[2] == {0, 3} and 3 not in may[1]


def test_pair_bounds_take_every_sample_and_the_ids_of_each():
    a = ([5, 9], np.array([[0.0, 0.0], [3.0, 0.0]]))   # apart
    b = ([9, 5], np.array([[0.0, 0.0], [0.5, 0.0]]))   # together, ids in another order
    must, may = bn.pair_bounds([a, b], 1.5, 0.01)
    assert must == {5: {9}, 9: {5}} and may == must


def test_judge_counts_missed_and_extra_senders():
    must = {0: {1, 2}, 1: {0}}
    may = {0: {1, 2, 3}, 1: {0, 4}}
    heard = {0: {1, 3, 7}, 1: {0, 4}, 2: set()}
    r = bn.judge(heard, must, may)
    assert r["missed"] == {0: [2]}          # 0 never heard 2, which was well in range
    assert r["extra"] == {0: [7]}           # 7 was never within comm_range + tol of 0
    assert r["band_pairs"] == 2 and r["must_pairs"] == 3 and r["heard_pairs"] == 5 and r["robots"] == 3


def test_exact_when_heard_lies_between_must_and_may():
    r = bn.judge({0: {1, 3}, 1: {0}}, {0: {1}, 1: {0}}, {0: {1, 3}, 1: {0}})
    assert not r["missed"] and not r["extra"]


def test_tolerance_grows_with_noise_speed_and_lag():
    assert bn.tolerance(0.0, 0.0, 5.0, 0.3) == 0.0
    assert bn.tolerance(0.2, 0.01, 5.0, 0.3) == pytest.approx(5 * math.sqrt(2) * 0.01 + 0.4 * 0.4)
    assert bn.tolerance(0.2, 0.0, 5.0, 0.5) > bn.tolerance(0.2, 0.0, 5.0, 0.3)


@pytest.mark.parametrize("text", ["40x1", "1x1@1", "40x0@1", "ax1@1", "40x1@"])
def test_bad_cases_are_usage_errors(text):
    with pytest.raises(argparse.ArgumentTypeError):
        bn.parse_case(text)


def test_case_parses():
    assert bn.parse_case("200x20@0.2") == (200, 20, 0.2)


def test_summary_line_gives_id_delivered_and_heard():
    line = ("robot 12: delivered 340, out of range 55, rejected 0 (none), chirps held back unbacked 0, filter updates 0, "
            "timers made anew 0, heard [3, 7, 11]; pheromone: 4 edges, merged 2, duplicates 0, rejected 0")
    assert bn.SUMMARY.findall(line) == [("12", "340", "3, 7, 11")]
    assert bn.SUMMARY.findall(line.replace("[3, 7, 11]", "[]")) == [("12", "340", "")]
