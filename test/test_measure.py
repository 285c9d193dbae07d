"""The measurement's samples: |V| and mean speed, both also over v_max, from ground truth."""
import numpy as np
import pytest

from collabots_ros.metrics.measurement import Measurement, Topology
from collabots_ros.metrics.experiment import write_series


def test_opposite_motion_cancels_in_V_but_not_in_speed(tmp_path):
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2))
    s = m.add(1.0, np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([[0.1, 0.0], [-0.1, 0.0]]), 0.8)
    assert s.v_mag == pytest.approx(0.0) and s.v_norm == pytest.approx(0.0)
    assert s.speed == pytest.approx(0.1) and s.speed_norm == pytest.approx(0.5)
    assert s.delta == pytest.approx(1.0) and m.formed_at == 1.0  # two robots, opposite on the ring
    text = write_series(m.samples, tmp_path / "s.csv").read_text().splitlines()
    assert text[0] == "t,delta,v_mag,v_norm,speed,speed_norm,n" and text[1].endswith(",0.5,2")


def test_learning_is_by_itself_or_from_an_informer_in_range():
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2))
    m.remember_positions(9.0, {0: (0.0, 0.0), 1: (1.0, 0.0), 2: (5.0, 0.0)})
    m.learned(0, 9.5, True, comm_range=1.5)    # the finder
    m.learned(1, 10.0, False, comm_range=1.5)  # 1.0 m from the finder: a relay
    m.learned(2, 10.0, False, comm_range=1.5)  # 4 m from robot 1 (told at the same moment), 5 m from the finder
    assert m.learned_how[0]["by_itself"] and m.learned_how[1]["in_range"]
    assert not m.learned_how[2]["in_range"] and m.learned_how[2]["nearest_informer"] == pytest.approx(4.0)


def test_an_informer_reported_just_after_the_relay_still_counts():
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2))
    m.remember_positions(9.8, {0: (0.0, 0.0), 1: (1.0, 0.0)})
    m.learned(1, 10.0, False, comm_range=1.5)  # the relay's pose arrives first
    assert not m.learned_how[1]["in_range"]
    m.learned(0, 10.1, True, comm_range=1.5)   # the finder's, 0.1 s later
    assert m.learned_how[1]["in_range"] and m.learned_how[0]["by_itself"]
    m.learned(2, 12.0, False, comm_range=1.5)
    assert m.learned_how[2]["nearest_informer"] == float("inf")  # not in the history at all


def test_a_robot_without_a_recent_state_is_silent():
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2))
    m.sim_time = 2.0
    m.heard_from(0)
    m.sim_time = 6.0
    m.heard_from(1)
    assert m.silent([0, 1, 2], after=3.0) == [0, 2]  # 2: never heard since the clock started
    assert m.silent([0, 1, 2], after=10.0) == []


def test_the_pheromone_union_merges_each_deposit_once_and_evaporates_on_sim_time():
    from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
    m = Measurement(Topology(0.0, 0.0, 1.0, 0.1, 0.5, v_max=0.2),
                    pheromone=PheromoneTable(PheromoneParams(evaporation_period=3.0), owner="measure"))
    robot = PheromoneTable(owner="4")
    dep = robot.deposit([0, 1, 2])
    assert m.pheromone.merge(dep) and not m.pheromone.merge(dep)  # a relay of the same deposit: once
    before = m.pheromone.tau(0, 1)
    m.evaporate_to(3.0)
    m.evaporate_to(2.0)  # a late status does not evaporate again
    assert m.pheromone.tau(0, 1) == pytest.approx(before * 0.9)
