import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabots_ros.core.aco import (
    AlphaSchedule,
    ACOParams,
    branching_factor,
    choice_probabilities,
    choose_next,
    greedy_trail,
)
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.core.trials import STAGNANT, reroute_trial

SEEDS = range(10)


def run_scenario(seed: int, pheromone: PheromoneParams, iterations: int = 50) -> dict:
    """Converge, block the trail's link that lies on the shortest path, re-converge."""
    trial = reroute_trial(seed, pheromone, iterations=iterations)
    return {
        "ratio": trial.ratio,
        "ratio_after_block": trial.ratio_after_block,
        "stagnation": trial.stagnation(iterations),
        "branching": [x.branching for x in trial.stats],
    }


@pytest.fixture(scope="module")
def results():
    on = [run_scenario(seed, PheromoneParams()) for seed in SEEDS]
    off = [run_scenario(seed, PheromoneParams(evaporation=False, limiting=False)) for seed in SEEDS]
    return on, off


# ---- the choice rule ---------------------------------------------------------------------------
def _line_map():
    m = TopologicalMap()
    c, a, b = m.add_place(0, 0), m.add_place(1, 0), m.add_place(0, 2)
    m.add_link(c, a)
    m.add_link(c, b)
    return m, c, a, b


def test_choice_probabilities_by_hand():
    m, c, a, b = _line_map()
    t = PheromoneTable()
    t.set_tau(c, a, 10.0)
    t.set_tau(c, b, 50.0)
    places, p = choice_probabilities(t, m, c, {c}, alpha=1.0, beta=0.0)
    assert dict(zip(places, p)) == pytest.approx({a: 1 / 6, b: 5 / 6})
    # beta = 1: eta = 1/length -> weights 10 * 1 and 50 * 0.5
    places, p = choice_probabilities(t, m, c, {c}, alpha=1.0, beta=1.0)
    assert dict(zip(places, p)) == pytest.approx({a: 10 / 35, b: 25 / 35})
    # a light reading at b doubles its eta: 10 * 1 vs 50 * 0.5 * 2
    places, p = choice_probabilities(t, m, c, {c}, 1.0, 1.0, eta_extra={b: 2.0})
    assert dict(zip(places, p)) == pytest.approx({a: 10 / 60, b: 50 / 60})
    assert choice_probabilities(t, m, c, {c, a, b}, 1.0, 1.0)[0] == []
    assert choose_next(t, m, c, {c, a, b}, 1.0, 1.0, np.random.default_rng(0)) is None
    rng = np.random.default_rng(1)
    picks = [choose_next(t, m, c, {c}, 1.0, 0.0, rng) for _ in range(3000)]
    assert picks.count(b) / 3000 == pytest.approx(5 / 6, abs=0.03)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.0, 100.0), min_size=4, max_size=4),
    st.floats(0.0, 5.0),
    st.floats(0.0, 8.0),
)
def test_choice_probabilities_sum_to_one(taus, alpha, beta):
    m = TopologicalMap.grid(0, 0, 2, 2, 1.0, diagonal=False)
    t = PheromoneTable(PheromoneParams(tau_min=0.0))
    for j, tau in zip(m.neighbours(4), taus):
        t.set_tau(4, j, tau)
    _, p = choice_probabilities(t, m, 4, {4}, alpha, beta, h=lambda j: float(j))
    assert np.all(np.isfinite(p)) and np.all(p >= 0)
    assert p.sum() == pytest.approx(1.0)


def test_alpha_schedule_rises_with_a_stable_trail_and_drops_after_a_change():
    s = AlphaSchedule(alpha_min=0.5, alpha_max=2.0, rise=10.0)
    assert s.alpha == 0.5
    for _ in range(11):
        s.observe([0, 1, 2])
    assert s.alpha == pytest.approx(0.5 + 1.5 * (1 - math.exp(-1.0)))
    s.notify_change()
    assert s.alpha == 0.5


def test_greedy_trail_and_branching_on_a_seeded_table():
    m = TopologicalMap.grid(0, 0, 2, 0, 1.0)  # 0 - 1 - 2
    t = PheromoneTable()
    assert greedy_trail(t, m, 0, 2) == ([0, 1, 2], 2.0)
    assert branching_factor(t, m, [0, 1, 2], 1.0, 1.0) == 1.0  # one way on at each place


# ---- the colony ----------------------------------------------------------------------------------
def test_converged_trail_within_5_percent_of_dijkstra(results):
    on, _ = results
    ratios = [r["ratio"] for r in on]
    print("trail / shortest:", np.round(ratios, 3))
    assert sum(r <= 1.05 for r in ratios) >= 9


def test_blocking_a_trail_link_reroutes_within_5_percent(results):
    on, _ = results
    ratios = [r["ratio_after_block"] for r in on]
    print("after block, trail / new shortest:", np.round(ratios, 3))
    assert sum(r <= 1.05 for r in ratios) >= 9


def test_ablation_no_evaporation_no_limiting_stagnates_earlier_and_reroutes_worse(results):
    on, off = results
    stag_on = float(np.median([r["stagnation"] for r in on]))
    stag_off = float(np.median([r["stagnation"] for r in off]))
    fail_on = sum(not r["ratio_after_block"] <= 1.05 for r in on)
    fail_off = sum(not r["ratio_after_block"] <= 1.05 for r in off)
    print(f"median stagnation iteration (branching <= {STAGNANT}): on {stag_on}, off {stag_off}")
    print(f"re-routing failures out of {len(on)}: on {fail_on}, off {fail_off}")
    assert stag_off < stag_on
    assert fail_off > fail_on
