import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabots_ros.core.aco import (
    ACOParams,
    AlphaSchedule,
    branching_factor,
    choice_probabilities,
    choose_next,
    greedy_trail,
)
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap
from collabots_ros.core.trials import reroute_trial

SEEDS = range(10)


def run_scenario(seed: int, pheromone: PheromoneParams, iterations: int = 50) -> dict:
    """Converge, block the trail's link that lies on the shortest path, re-converge."""
    trial = reroute_trial(seed, pheromone, iterations=iterations)
    return {
        "ratio": trial.ratio,
        "ratio_after_block": trial.ratio_after_block,
        "stagnation": trial.stagnation(iterations),
        "branching": [x.branching for x in trial.stats],
        "max_tau": max(x.max_tau for x in trial.stats),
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


def test_ablation_no_evaporation_no_limiting_stagnates_and_reroutes_worse(results):
    """Without evaporation and limiting, tau grows without bound, the choice narrows onto the trail
    (lower lambda-branching) and re-routing after a block fails more often. (The stagnation
    *iteration* is 0 either way since the progress heuristic concentrates the choice at once.)"""
    on, off = results
    branch_on = float(np.median([np.nanmean(r["branching"][10:]) for r in on]))
    branch_off = float(np.median([np.nanmean(r["branching"][10:]) for r in off]))
    fail_on = sum(not r["ratio_after_block"] <= 1.05 for r in on)
    fail_off = sum(not r["ratio_after_block"] <= 1.05 for r in off)
    print(f"median mean branching (it. 10+): on {branch_on:.3f}, off {branch_off:.3f}")
    print(f"re-routing failures out of {len(on)}: on {fail_on}, off {fail_off}")
    print(f"max tau: on {max(r['max_tau'] for r in on):.1f}, off {min(r['max_tau'] for r in off):.1f} (least)")
    assert branch_off < branch_on
    assert fail_off > fail_on
    assert max(r["max_tau"] for r in on) <= 100.0 < min(r["max_tau"] for r in off)


# ---- the colony on maps: vectorised rule, backtracking, failure reasons, aging, local search -----
from collabots_ros.core.aco import AntColony, ColonyRun  # noqa: E402
from collabots_ros.core.ant_walk import ARRIVED, BOUND  # noqa: E402
from collabots_ros.core.path_search import shortcut_path, tube_path  # noqa: E402


def test_vectorised_choice_weights_are_the_rule_of_choice_probabilities():
    m = TopologicalMap.grid(0, 0, 4, 3, 1.0, blocked=lambda x, y: (x, y) == (2, 1))
    t = PheromoneTable()
    t.deposit([0, 1, 2, 3], hops=0)
    t.deposit([0, 6], hops=2)
    target = m.nearest_place(4, 3)
    for progress in (False, True):
        colony = AntColony(m, t, ACOParams(alpha=1.5, beta=3.0, progress_heuristic=progress))
        w = colony.choice_weights(target, 1.5, 3.0)
        adj = m.adjacency()
        for i in range(m.n_places):
            places, p = choice_probabilities(t, m, i, {i}, 1.5, 3.0, h=colony.remaining(target), unit=colony.unit)
            row = {int(j): w[i, k] for k, j in enumerate(adj.nbr[i]) if j >= 0}
            total = sum(row.values())
            assert {j: row[j] / total for j in places} == pytest.approx(dict(zip(places, p)), rel=1e-9)


def test_progress_heuristic_by_hand():
    m, c, a, b = _line_map()  # c=(0,0), a=(1,0), b=(0,2); target a: h(c)=1, h(a)=0, h(b)=sqrt5
    t = PheromoneTable()
    h = lambda j: math.dist(m.position(j), m.position(a))  # noqa: E731
    places, p = choice_probabilities(t, m, c, {c}, 1.0, 1.0, h=h, unit=1.0)
    # excess effort: to a 1 + 0 - 1 = 0, to b 2 + sqrt5 - 1; eta = 1 / (excess + unit)
    ea, eb = 1.0 / 1.0, 1.0 / (2.0 + math.sqrt(5) - 1.0 + 1.0)
    assert dict(zip(places, p)) == pytest.approx({a: ea / (ea + eb), b: eb / (ea + eb)})


def _dead_end_map():
    """Source 0 at the junction of a dead-end spur (0-1-2-3) and the way to the target (0-4-5)."""
    m = TopologicalMap()
    for x, y in [(0, 0), (1, 0), (2, 0), (3, 0), (0, 1), (0, 2)]:
        m.add_place(x, y)
    for i, j in [(0, 1), (1, 2), (2, 3), (0, 4), (4, 5)]:
        m.add_link(i, j)
    return m


def test_backtracking_ants_survive_dead_ends_and_stats_say_why_ants_fail():
    m = _dead_end_map()
    # no heuristic, the spur and the way on equally likely: half the ants enter the spur
    ap = {"goal_heuristic": False, "beta": 0.0, "elitist": False, "shortcut": False, "step_cap": 0.0}
    dying = AntColony(m, PheromoneTable(), ACOParams(backtrack=False, **ap), np.random.default_rng(0))
    st = dying.run(0, 5, 400, 1).stats[0]
    assert st.arrived + st.dead_ends == 400 and st.length_capped == 0 and st.backtracks == 0
    assert st.dead_ends == pytest.approx(200, abs=40)
    back = AntColony(m, PheromoneTable(), ACOParams(backtrack=True, **ap), np.random.default_rng(0))
    run = back.run(0, 5, 400, 1)
    st = run.stats[0]
    assert st.arrived == 400 and st.dead_ends == 0
    assert run.best_path == [0, 4, 5] and run.best_length == 2.0  # the spur was popped off the path
    assert st.backtracks == pytest.approx(200 * 3, rel=0.25)  # a spur visit costs 3 steps back
    capped = AntColony(m, PheromoneTable(), ACOParams(backtrack=True, max_steps=3, **ap), np.random.default_rng(0))
    st = capped.run(0, 5, 400, 1).stats[0]
    assert st.arrived + st.length_capped == 400 and st.length_capped == pytest.approx(200, abs=40)


def test_length_bound_ends_a_walk_where_path_weight_plus_h_reaches_the_limit():
    """Dead-end map, target 5 at (0, 2), uniform choice: on the spur, place 1 has g + h = 1 + sqrt 5
    and place 2 has 2 + sqrt 8; on the way to the target g + h is 2 at every place."""
    m = _dead_end_map()
    ap = ACOParams(beta=0.0, elitist=False, shortcut=False, tube=0, step_cap=0.0, bound=1.5)
    colony = AntColony(m, PheromoneTable(), ap, np.random.default_rng(0))
    w = colony.choice_weights(5, 1.0, 0.0)
    for limit, spur in ((1 + math.sqrt(5), [0, 1]), (4.0, [0, 1, 2]), (math.inf, None)):
        walk = colony._walk(0, 5, w, 200, 100, limit)
        bounded = np.flatnonzero(walk.status == BOUND)
        assert all(walk.path(a) == spur for a in bounded)
        assert all(walk.path(a) == [0, 4, 5] for a in np.flatnonzero(walk.status == ARRIVED))
        assert (bounded.size == pytest.approx(100, abs=25)) if spur else bounded.size == 0
    colony.best_path, colony.best_length = [0, 4, 5], 2.0  # limit = 1.5 x 2 = 3 < 1 + sqrt 5
    st = colony.run(0, 5, 400, 1).stats[0]
    assert st.arrived + st.bounded == 400 and st.bounded == pytest.approx(200, abs=40) and st.backtracks == 0
    off = AntColony(m, PheromoneTable(), ACOParams(beta=0.0, elitist=False, shortcut=False, tube=0,
                                                   step_cap=0.0, bound=0.0), np.random.default_rng(0))
    off.best_path, off.best_length = [0, 4, 5], 2.0
    st = off.run(0, 5, 400, 1).stats[0]
    assert st.arrived == 400 and st.bounded == 0 and st.backtracks > 0


def test_array_greedy_read_out_is_greedy_trail():
    m = TopologicalMap.grid(0, 0, 9, 9, 1.0, blocked=lambda x, y: x == 4 and y < 7)
    t = PheromoneTable()
    rng = np.random.default_rng(5)
    colony = AntColony(m, t, ACOParams(), rng)
    s, g = m.nearest_place(0, 0), m.nearest_place(9, 0)
    assert colony._greedy(s, g, colony.edge_tau()) == greedy_trail(t, m, s, g)  # all at the floor
    for _ in range(30):
        a, b = (int(v) for v in rng.integers(m.n_places, size=2))
        path, _ = m.shortest_path(a, b)
        if len(path) >= 2:
            t.deposit(path, hops=float(rng.integers(0, 4)))
        got, want = colony._greedy(s, g, colony.edge_tau()), greedy_trail(t, m, s, g)
        assert got[0] == want[0] and got[1] == pytest.approx(want[1])


def test_run_returns_the_trail_and_normalised_aging_deposits_by_hand():
    m = TopologicalMap.grid(0, 0, 5, 0, 1.0)  # a corridor 0 - 1 - ... - 5
    t = PheromoneTable()
    colony = AntColony(m, t, ACOParams(elitist=False), np.random.default_rng(0))
    run = colony.run(0, 5, 3, 1)
    assert isinstance(run, ColonyRun) and run.trail == [0, 1, 2, 3, 4, 5] and run.trail_length == 5.0
    assert len(run) == 1 and run[0].arrived == 3
    # straight route: hops = 5 / 5 = 1, s = 0.9, one deposit from nothing: 0.9 * 0.33 * 100
    assert t.tau(2, 3) == pytest.approx(0.9 * 33.0, rel=1e-9)
    literal = PheromoneTable()
    AntColony(m, literal, ACOParams.literal(), np.random.default_rng(0)).run(0, 5, 3, 1)
    assert literal.tau(2, 3) == pytest.approx(0.9 ** 5 * 33.0, rel=1e-9)  # hops = path length


def test_elitist_deposit_reinforces_the_best_so_far_each_iteration():
    m = TopologicalMap.grid(0, 0, 3, 0, 1.0)
    t = PheromoneTable()
    colony = AntColony(m, t, ACOParams(elitist=True), np.random.default_rng(0))
    colony.run(0, 3, 1, 1)
    one = t.tau(0, 1)
    colony.best_path = [0, 1, 2, 3]  # same path: deposits once per iteration, not twice
    colony.run(0, 3, 1, 1)
    assert t.tau(0, 1) == pytest.approx(one * 0.9 + 0.9 * 0.33 * (100 - one * 0.9), rel=1e-9)


def test_shortcut_path_never_lengthens_and_cuts_corners():
    m = TopologicalMap.grid(0, 0, 2, 2, 1.0)
    p = [m.nearest_place(x, y) for x, y in [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]]
    q = shortcut_path(m, p)
    assert q[0] == p[0] and q[-1] == p[-1]
    assert m.path_length(q) == pytest.approx(2 + math.sqrt(2))  # (1,0) -> (2,1) on the diagonal
    assert shortcut_path(m, p[:2]) == p[:2]


def test_tube_path_is_the_shortest_path_within_the_tube():
    """A U-shaped detour around a wall: radius 0 keeps the path's own places, radius 1 reaches the
    straight row beside it, and no radius makes a path longer."""
    m = TopologicalMap.grid(0, 0, 6, 3, 1.0, diagonal=False, blocked=lambda x, y: y == 1 and 1 <= x <= 5)
    at = lambda x, y: m.nearest_place(x, y)  # noqa: E731
    # 0,0 -> up the left column to row 2, along row 2, down to 6,0: around the wall
    detour = [at(0, 0), at(0, 1), at(0, 2), at(1, 2), at(2, 2), at(3, 2), at(4, 2), at(5, 2), at(6, 2), at(6, 1), at(6, 0)]
    assert m.path_length(detour) == 10.0
    assert tube_path(m, detour, 0) == detour  # the only path among its own places
    # row 3 lies one link from the path but is no shorter; row 0 is two links away (behind the wall)
    assert m.path_length(tube_path(m, detour, 1)) == 10.0
    straight = tube_path(m, detour, 3)
    assert straight == [at(x, 0) for x in range(7)] and m.path_length(straight) == 6.0
    zigzag = [at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0), at(5, 0), at(6, 0)]
    assert tube_path(m, zigzag, 2) == zigzag  # already shortest: unchanged


def test_tube_local_search_runs_on_the_iteration_best_and_is_remembered():
    m = TopologicalMap.grid(0, 0, 7, 7, 1.0)
    s, t = m.nearest_place(0, 0), m.nearest_place(7, 7)
    colony = AntColony(m, PheromoneTable(), ACOParams(beta=0.5, tube=1), np.random.default_rng(3))
    run = colony.run(s, t, 5, 3)
    assert run.best_length == pytest.approx(7 * math.sqrt(2))  # the diagonal, straightened by the tube
    assert len(colony._tube_seen) >= 1
    off = AntColony(m, PheromoneTable(), ACOParams(beta=0.5, tube=0, shortcut=False), np.random.default_rng(3))
    assert off.run(s, t, 5, 3).best_length > run.best_length


def test_aco_params_validation():
    with pytest.raises(ValueError, match="aging_hops"):
        ACOParams(aging_hops="relay")
    with pytest.raises(ValueError, match="step_cap"):
        ACOParams(step_cap=0.5)
    with pytest.raises(ValueError, match="max_steps"):
        ACOParams(max_steps=0)
    with pytest.raises(ValueError, match="tube"):
        ACOParams(tube=-1)
    with pytest.raises(ValueError, match="bound"):
        ACOParams(bound=0.9)
    assert ACOParams.literal().tube == 0 and ACOParams().tube == 1
    assert ACOParams.literal().bound == 0.0 and ACOParams().bound == 1.5


def test_colony_solves_pairs_of_a_public_benchmark_map():
    """random-32-32-10 (Moving AI), three pairs of the map's own .scen from short to long: the
    greedy trail ends within 5 % of the benchmark's optimal length, and every ant arrives."""
    from pathlib import Path

    from collabots_ros.core.movingai import read_scen

    data = Path(__file__).resolve().parents[2] / "bench" / "data" / "maps"
    m = TopologicalMap.from_movingai(data / "random-32-32-10.map")
    scen = sorted(read_scen(data / "random-32-32-10-random-1.scen"), key=lambda s: s.optimal)
    for s in (scen[50], scen[250], scen[-1]):
        colony = AntColony(m, PheromoneTable(), ACOParams(), np.random.default_rng(7))
        run = colony.run(m.place_at_cell(*s.start), m.place_at_cell(*s.goal), 10, 40)
        print(f"optimal {s.optimal:.2f}: trail {run.trail_length:.2f}")
        assert run.trail_length <= 1.05 * s.optimal
        last = run.stats[-1]  # no ant is lost: each arrives or is ended by the length bound
        assert last.arrived >= 1 and last.arrived + last.bounded == 10
