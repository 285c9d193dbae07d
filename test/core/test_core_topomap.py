import math

import numpy as np
import pytest

from collabots_ros.core.topomap import TopologicalMap


def test_grid_places_links_and_dijkstra_by_hand():
    # 3 x 3 lattice without diagonals: corner to corner is 4 unit hops
    m = TopologicalMap.grid(0, 0, 2, 2, 1.0, diagonal=False)
    assert m.n_places == 9
    assert len(m.links()) == 12
    path, length = m.shortest_path(0, 8)
    assert length == pytest.approx(4.0)
    assert path[0] == 0 and path[-1] == 8 and len(path) == 5
    assert m.path_length(path) == pytest.approx(length)


def test_diagonal_and_costs_change_the_shortest_path():
    m = TopologicalMap.grid(0, 0, 2, 2, 1.0, diagonal=True)
    assert m.shortest_path(0, 8)[1] == pytest.approx(2 * math.sqrt(2))
    # the centre is rough terrain (x3): every link touching (1, 1) costs 3 x length
    rough = lambda x1, y1, x2, y2: 3.0 if (x1, y1) == (1, 1) or (x2, y2) == (1, 1) else 1.0  # noqa: E731
    m2 = TopologicalMap.grid(0, 0, 2, 2, 1.0, cost=rough)
    path, length = m2.shortest_path(0, 8)
    assert 4 not in path
    assert length == pytest.approx(2 + math.sqrt(2))  # one diagonal through a corner cell + 2 straight


def test_blocked_places_no_corner_cutting_and_inf_cost():
    m = TopologicalMap.grid(0, 0, 2, 2, 1.0, blocked=lambda x, y: (x, y) == (1, 0))
    assert m.n_places == 8
    a, b = m.nearest_place(0, 0), m.nearest_place(2, 0)
    # (0,0)-(1,1) diagonal would cut the blocked corner (1,0): not linked
    assert not m.has_link(a, m.nearest_place(1, 1))
    assert m.shortest_path(a, b)[1] == pytest.approx(4.0)
    wall = lambda x1, y1, x2, y2: math.inf if max(x1, x2) >= 1 and min(x1, x2) < 1 else 1.0  # noqa: E731
    m2 = TopologicalMap.grid(0, 0, 2, 2, 1.0, cost=wall)
    assert m2.shortest_path(0, 2) == ([], math.inf)


def test_block_unblock_nearest_and_errors():
    m = TopologicalMap()
    a, b, c = m.add_place(0, 0), m.add_place(1, 0), m.add_place(0.5, 1)
    m.add_link(a, b)
    m.add_link(a, c, cost=2.0)
    m.add_link(c, b)
    assert m.shortest_path(a, b) == ([a, b], 1.0)
    m.block_link(b, a)
    assert sorted(m.neighbours(a)) == [c]
    path, length = m.shortest_path(a, b)
    assert path == [a, c, b] and length == pytest.approx(3 * math.hypot(0.5, 1))
    assert m.path_length([a, b]) == math.inf
    m.unblock_link(a, b)
    assert m.shortest_path(a, b)[1] == 1.0
    assert m.nearest_place(0.9, 0.2) == b
    with pytest.raises(ValueError, match="cost"):
        m.add_link(a, b, cost=0.5)
    with pytest.raises(ValueError, match="place index"):
        m.neighbours(7)
    with pytest.raises(ValueError, match="no link"):
        m.block_link(b, b)
    with pytest.raises(ValueError, match="multiplier"):
        TopologicalMap.grid(0, 0, 1, 1, 1.0, cost=lambda *a: 0.2)


# ---- occupancy grids: cells <-> places without a search ------------------------------------------
def test_from_occupancy_places_links_and_cells():
    free = np.array([[True, True, False],
                     [True, True, True]])
    m = TopologicalMap.from_occupancy(free, spacing=0.5, origin=(1.0, 2.0))
    assert m.n_places == 5
    a = m.place_at_cell(0, 0)
    assert m.position(a) == (1.0, 2.0) and m.cell_of(a) == (0, 0)
    assert m.place_at_cell(2, 0) is None  # blocked cell
    c = m.place_at_cell(2, 1)
    assert m.position(c) == (2.0, 2.5) and m.cell_of(c) == (2, 1)
    b = m.place_at_cell(1, 0)
    assert m.weight(a, m.place_at_cell(1, 1)) == pytest.approx(0.5 * math.sqrt(2))
    assert not m.has_link(b, c)  # the diagonal would cut the blocked corner (2, 0)
    with pytest.raises(ValueError, match="bool"):
        TopologicalMap.from_occupancy(np.ones((2, 2), dtype=int))
    with pytest.raises(ValueError, match="outside"):
        m.place_at_cell(3, 0)


def test_nearest_place_on_a_lattice_equals_the_exhaustive_search():
    rng = np.random.default_rng(3)
    free = rng.random((12, 15)) > 0.3
    m = TopologicalMap.from_occupancy(free, spacing=0.7, origin=(-1.0, 0.5))
    xy = np.array([m.position(i) for i in range(m.n_places)])
    for x, y in rng.uniform([-3, -2], [12, 10], size=(400, 2)):
        d2 = ((xy - (x, y)) ** 2).sum(axis=1)
        assert d2[m.nearest_place(x, y)] == pytest.approx(d2.min())
    assert m.lattice is not None
    m.add_place(100.0, 100.0)  # off the lattice: falls back to the scan, still right
    assert m.lattice is None and m.nearest_place(99.0, 99.0) == m.n_places - 1


def test_adjacency_arrays_follow_links_and_blocks():
    m = TopologicalMap.grid(0, 0, 2, 0, 1.0)  # 0 - 1 - 2
    adj = m.adjacency()
    assert sorted(int(j) for j in adj.nbr[1] if j >= 0) == [0, 2]
    assert adj.edges[adj.edge[1, list(adj.nbr[1]).index(2)]] == (1, 2)
    m.block_link(1, 2)
    adj2 = m.adjacency()
    assert adj2 is not adj and sorted(int(j) for j in adj2.nbr[1] if j >= 0) == [0]
    assert np.isinf(adj2.weight[2]).all()


def test_shared_grid_is_one_read_only_map_per_arguments():
    a = TopologicalMap.shared_grid(0.0, 0.0, 3.0, 2.0, 0.5)
    assert a is TopologicalMap.shared_grid(0, 0, 3, 2, 0.5)  # the robot nodes of a process share it
    assert a is not TopologicalMap.shared_grid(0.0, 0.0, 3.0, 2.0, 0.25)
    fresh = TopologicalMap.grid(0.0, 0.0, 3.0, 2.0, 0.5)
    assert a.n_places == fresh.n_places
    assert len(a.links()) == len(fresh.links())
    for change in (lambda: a.add_place(9.0, 9.0), lambda: a.add_link(0, 5), lambda: a.block_link(0, 1),
                   lambda: a.unblock_link(0, 1)):
        with pytest.raises(ValueError, match="shared"):
            change()
    fresh.block_link(0, 1)  # a map built with grid is the caller's own
    assert not a.link(0, 1).blocked
