"""metrics/crossing.py (bench/bench_assembly.py --processes): the trench's far edge from a scenario, and judging
one launcher run (result.json + robot logs) as test/runtime/test_runtime_assembly.py does. Pure: no ROS."""
from pathlib import Path

import pytest
import yaml

from collabots_ros.metrics import crossing

ROOT = Path(__file__).resolve().parents[2]

SCENARIOS = ROOT / "config" / "scenarios"


@pytest.mark.parametrize("name, edge", [("gap", 3.1), ("gap_narrow", 3.1), ("gap_two", 5.0), ("slope_group", 3.5)])
def test_far_edge_of_the_gap_scenarios(name, edge):
    d = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    assert crossing.far_edge(d) == pytest.approx(edge)


def test_far_edge_ignores_other_zones_and_other_axes():
    d = {"terrain": {"difficult_zones": [
        {"kind": "gap", "center": [2.0, 1.0], "width": 0.2, "axis": "x"},
        {"kind": "gap", "center": [9.0, 1.0], "width": 0.2, "axis": "y"},
        {"kind": "ramp", "center": [8.0, 1.0], "width": 1.0, "length": 1.0},
        {"kind": "slope", "center": [9.0, 1.0], "width": 1.0, "length": 1.0, "axis": "y"},
    ]}}
    assert crossing.far_edge(d) == pytest.approx(2.1)
    d["terrain"]["difficult_zones"].append({"kind": "slope", "center": [3.0, 1.5], "width": 3.0, "length": 1.0})
    assert crossing.far_edge(d) == pytest.approx(3.5)  # a ramp's crest
    with pytest.raises(ValueError):
        crossing.far_edge({"terrain": {"difficult_zones": []}})
    with pytest.raises(ValueError):
        crossing.far_edge({})


@pytest.mark.parametrize("count, need", [(1, 1), (2, 2), (3, 3), (4, 3), (6, 3), (7, 4), (8, 4), (10, 5)])
def test_needed_across(count, need):
    assert crossing.needed_across(count) == need


LOGS = ("[robot_0]: link attach 0-1: ok\n[robot_2]: link attach 2-1: refused\n"
        "[robot_3]: link attach 3-4: ok\n[robot_0]: link detach 0-1: ok\n")


# the launcher's stop line when --until-reached 3 ended the run (3 on the target area holding no link)
LET_GO = "swarm: stopping (3 robots reached the target area) ...\n"
BOUND = "swarm: stopping (duration 150 sim s reached) ...\n"


def result(xs, first=42.5, sim=61.0):
    return {"final_positions": {str(i): [x, 1.5] for i, x in enumerate(xs)}, "first_on_target": first, "died": [],
            "sim_time": sim}


def test_judge_crossed():
    j = crossing.judge(result([3.5, 3.2, 4.9, 1.0, 3.0, 2.0]), LOGS, 3.1, 6, LET_GO)
    assert j == {"links": 2, "across": ["0", "1", "2"], "first_on_target": 42.5, "reached": 61.0, "crossed": True}


def test_judge_sorts_ids_numerically():
    j = crossing.judge(result([0.0] * 10 + [4.0, 4.0]), LOGS, 3.1, 12, LET_GO)
    assert j["across"] == ["10", "11"] and not j["crossed"]


@pytest.mark.parametrize("xs, logs, stdout, why", [
    ([3.5, 3.2, 4.9, 1.0, 3.0, 2.0], "", LET_GO, "no link made"),
    ([3.5, 3.2, 3.1, 1.0, 3.0, 2.0], LOGS, LET_GO, "only 2 beyond the edge (3.1 itself is not beyond)"),
    ([3.5, 3.2, 4.9, 1.0, 3.0, 2.0], LOGS, BOUND, "the bound ended it: 3 never reached the target area let go"),
])
def test_judge_not_crossed(xs, logs, stdout, why):
    j = crossing.judge(result(xs), logs, 3.1, 6, stdout)
    assert not j["crossed"], why
    assert (j["reached"] is None) == (stdout is BOUND)


def test_judge_needs_half_of_a_larger_swarm():
    xs = [4.0, 4.0, 4.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    assert not crossing.judge(result(xs), LOGS, 3.1, 8, LET_GO)["crossed"]
    assert crossing.judge(result(xs[:3] + [4.0] + xs[4:]), LOGS, 3.1, 8, LET_GO)["crossed"]


def test_judge_without_a_result_json():
    j = crossing.judge(None, LOGS, 3.1, 6, "")
    assert j == {"links": 2, "across": [], "first_on_target": None, "reached": None, "crossed": False}
