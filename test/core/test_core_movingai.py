from pathlib import Path

import numpy as np
import pytest

from collabots_ros.core.movingai import MapFormatError, Scenario, read_map, read_scen, write_map, write_scen
from collabots_ros.core.topomap import TopologicalMap

DATA = Path(__file__).resolve().parents[2] / "bench" / "data" / "maps"


def test_map_round_trip_and_characters(tmp_path):
    p = tmp_path / "t.map"
    p.write_text("type octile\nheight 2\nwidth 3\nmap\n.@T\nGSO\n")
    free = read_map(p)
    assert free.tolist() == [[True, False, False], [True, True, False]]
    write_map(tmp_path / "u.map", free)
    assert read_map(tmp_path / "u.map").tolist() == free.tolist()


@pytest.mark.parametrize("text, match", [
    ("type octile\nheight 2\nwidth 3\nmap\n...\n", "2 rows announced"),
    ("type octile\nheight 1\nwidth 3\nmap\n..\n", "width is 3"),
    ("type octile\nheight 1\nwidth 3\nmap\n.x.\n", "unknown map characters"),
    ("type octile\nwidth 3\nmap\n...\n", "height"),
])
def test_bad_map_files_name_the_problem(tmp_path, text, match):
    p = tmp_path / "bad.map"
    p.write_text(text)
    with pytest.raises(MapFormatError, match=match):
        read_map(p)


def test_scen_round_trip_and_bad_line(tmp_path):
    s = [Scenario(3, "m.map", 32, 32, (1, 2), (3, 4), 2.82842712)]
    write_scen(tmp_path / "a.scen", s)
    assert read_scen(tmp_path / "a.scen") == s
    (tmp_path / "b.scen").write_text("version 1\n1\tm.map\t32\n")
    with pytest.raises(MapFormatError, match="9 fields"):
        read_scen(tmp_path / "b.scen")


def test_core_dijkstra_reproduces_the_benchmark_optima():
    """The official .scen optima (octile, no corner cutting) from our map reader and Dijkstra."""
    m = TopologicalMap.from_movingai(DATA / "random-32-32-10.map")
    scen = read_scen(DATA / "random-32-32-10-random-1.scen")
    for s in scen[::23]:
        a, b = m.place_at_cell(*s.start), m.place_at_cell(*s.goal)
        assert m.shortest_path(a, b)[1] == pytest.approx(s.optimal, abs=1e-6)
    assert m.n_places == int(read_map(DATA / "random-32-32-10.map").sum()) == 922
    assert np.isfinite(m.shortest_path(0, m.n_places - 1)[1])
