"""The way to the target: loop-erased places, one deposit on the longest linked run ending at the target."""
import pytest

from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.core.trail import Trail


def _trail(**pp):
    topomap = TopologicalMap.grid(0.0, 0.0, 2.0, 2.0, 0.5)  # 5 x 5 places, 8-connected
    return topomap, Trail(topomap, PheromoneTable(PheromoneParams(**pp), owner="7"))


def test_loop_is_erased_and_repeats_are_one_place():
    m, t = _trail()
    for x, y in [(0.0, 0.0), (0.05, 0.02), (0.5, 0.0), (1.0, 0.0), (1.0, 0.5), (0.5, 0.5), (0.5, 0.0), (0.5, 0.5)]:
        assert t.visit(x, y, on_target=False) is None
    # (0.5, 0) -> ... -> (0.5, 0) was a loop: erased; then on to (0.5, 0.5)
    assert t.places == [m.nearest_place(0.0, 0.0), m.nearest_place(0.5, 0.0), m.nearest_place(0.5, 0.5)]


def test_deposit_once_on_reaching_the_target_with_aging():
    m, t = _trail()
    for x in (0.0, 0.5, 1.0):
        assert t.visit(x, 0.0, on_target=False) is None
    laid = t.visit(1.5, 0.0, on_target=True)
    path = [m.nearest_place(x, 0.0) for x in (0.0, 0.5, 1.0, 1.5)]
    assert laid is not None and laid.path == path
    assert laid.deposit.edges == [(path[0], path[1]), (path[1], path[2]), (path[2], path[3])]
    # aging normalised by the straight distance: a straight run ages as one hop, whatever its length
    assert laid.deposit.amounts == pytest.approx([0.9] * 3)
    assert t.pheromone.tau(path[0], path[1]) > t.pheromone.params.tau_min
    assert t.visit(1.5, 0.0, on_target=True) is None and t.visit(2.0, 0.0, on_target=True) is None  # once


def test_a_detour_ages_more_than_a_straight_run():
    m, t = _trail()
    for x, y in [(0.0, 0.0), (0.0, 0.5), (0.5, 0.5), (1.0, 0.5)]:  # up, then along: 1.5 m for 1.12 m straight
        t.visit(x, y, on_target=False)
    laid = t.visit(1.0, 0.0, on_target=True)  # and down: 2.0 m of path for 1.0 m straight
    assert laid.deposit.amounts == pytest.approx([0.9 ** 2.0] * 4)


def test_only_the_linked_run_ending_at_the_target_is_laid():
    m, t = _trail()
    for x, y in [(0.0, 0.0), (0.5, 0.0), (2.0, 2.0), (1.5, 2.0)]:  # a jump (odometry, teleport) breaks the run
        t.visit(x, y, on_target=False)
    laid = t.visit(1.0, 2.0, on_target=True)
    assert laid.path == [m.nearest_place(2.0, 2.0), m.nearest_place(1.5, 2.0), m.nearest_place(1.0, 2.0)]


def test_no_deposit_from_a_single_place_or_a_broken_run():
    _, t = _trail()
    assert t.visit(0.0, 0.0, on_target=True) is None and not t.deposited  # nothing travelled yet
    _, t = _trail()
    t.visit(0.0, 0.0, on_target=False)
    assert t.visit(2.0, 2.0, on_target=True) is None and t.deposited  # no linked run: nothing, and not again
    assert t.pheromone.as_dict() == {}
