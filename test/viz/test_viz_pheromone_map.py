"""The pheromone map PNG: the links above the floor, strongest drawn last."""
from pathlib import Path

from collabots_ros.core.pheromone import PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.sim.scenario import load_scenario
from collabots_ros.viz.markers import scenario_markers
from collabots_ros.viz.pheromone_map import pheromone_picture, trail_segments

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def test_segments_leave_out_the_floor_and_sort_by_strength():
    topomap = TopologicalMap.grid(0.0, 0.0, 2.0, 2.0, 0.5)
    table = PheromoneTable()
    a, b, c = (topomap.nearest_place(x, y) for x, y in ((0.0, 0.0), (0.5, 0.0), (1.0, 0.0)))
    table.deposit([a, b, c])
    table.deposit([b, c])
    segs, taus = trail_segments(topomap, table.as_dict(), table.params.tau_min)
    assert segs == [((0.0, 0.0), (0.5, 0.0)), ((0.5, 0.0), (1.0, 0.0))]
    assert taus[0] < taus[1] <= table.params.tau_max


def test_picture_of_the_closing_scenario(tmp_path):
    sc = load_scenario(SCENARIOS / "closing.yaml")
    topomap = TopologicalMap.grid(0.0, 0.0, sc.arena.width, sc.arena.height, 0.5)
    table = PheromoneTable()
    table.deposit([topomap.nearest_place(x, 1.0) for x in (1.0, 1.5, 2.0, 2.5, 3.0)])
    png = pheromone_picture(scenario_markers(sc, 0.78), sc.arena.width, sc.arena.height, topomap, table.as_dict(),
                            table.params.tau_min, table.params.tau_max, tmp_path / "p.png", closings=sc.events)
    assert png.exists() and png.stat().st_size > 5000
