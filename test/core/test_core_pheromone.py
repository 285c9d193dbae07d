import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabots_ros.core.pheromone import Deposit, PheromoneParams, PheromoneTable


# ---- the paper's rules against hand-computed values ---------------------------------------------
def test_three_evaporations_of_100_give_72_9():
    t = PheromoneTable()
    t.set_tau(0, 1, 100.0)
    for _ in range(3):
        t.evaporate()
    assert t.tau(0, 1) == pytest.approx(72.9, rel=1e-9)  # 100 * 0.9^3


def test_evaporation_by_elapsed_time_on_own_clock():
    t = PheromoneTable(PheromoneParams(evaporation_period=0.5))
    t.set_tau(0, 1, 100.0)
    t.evaporate(dt=1.5)  # three periods
    assert t.tau(0, 1) == pytest.approx(72.9, rel=1e-9)
    t.evaporate(dt=0.0)
    assert t.tau(0, 1) == pytest.approx(72.9, rel=1e-9)


def test_smoothing_50_toward_100_gives_66_5():
    t = PheromoneTable()
    t.set_tau(0, 1, 50.0)
    t.deposit([0, 1], hops=0)
    assert t.tau(0, 1) == pytest.approx(66.5, rel=1e-9)  # 50 + 0.33 * (100 - 50)


def test_aging_over_3_hops_gives_0_729_and_new_trail_starts_at_delta_tau_max():
    t = PheromoneTable()
    d = t.deposit([4, 5], hops=3)
    assert d.amounts == [pytest.approx(0.729)]
    assert d.deposit_id == "robot:1" and d.edges == [(4, 5)]
    assert t.tau(4, 5) == pytest.approx(0.729 * 0.33 * 100, rel=1e-9)  # aged new trail
    t.deposit([7, 8])
    assert t.tau(8, 7) == pytest.approx(33.0, rel=1e-9)  # delta * tau_max


def test_limiting_keeps_tau_at_or_below_tau_max_and_floor_holds():
    t = PheromoneTable()
    for _ in range(200):
        t.deposit([0, 1])
    assert t.tau(0, 1) == pytest.approx(100.0) and t.tau(0, 1) <= 100.0
    for _ in range(500):
        t.evaporate()
    assert t.tau(0, 1) == pytest.approx(1.0)  # tau_min floor
    assert t.tau(5, 6) == 1.0  # unknown edge reads as the floor


def test_switches_off_give_plain_rules():
    t = PheromoneTable(PheromoneParams(evaporation=False, aging=False, limiting=False))
    for _ in range(5):
        t.deposit([0, 1], hops=7)
        t.evaporate()
    assert t.tau(0, 1) == pytest.approx(5 * 33.0, rel=1e-9)  # additive, no aging, no evaporation, no cap


def test_merge_rejects_bad_deposits_and_duplicates():
    a, b = PheromoneTable(owner="a"), PheromoneTable(owner="b")
    d = a.deposit([0, 1, 2], hops=1)
    assert b.merge(d) is True
    assert b.tau(1, 2) == pytest.approx(a.tau(1, 2), rel=1e-12)
    before = b.as_dict()
    assert b.merge(d) is False and b.duplicates == 1 and b.as_dict() == before
    assert a.merge(d) is False  # own echo
    for bad in (
        Deposit("c:1", "c", [(0, 1)], [math.nan], 0),
        Deposit("c:2", "c", [(0, 1)], [-1.0], 0),
        Deposit("c:3", "c", [(0, 1)], [math.inf], 0),
        Deposit("c:4", "c", [(0, 1), (1, 2)], [1.0], 0),
        Deposit("c:5", "c", [(1, 1)], [1.0], 0),
    ):
        assert b.merge(bad) is False
    assert b.rejected == 5 and b.as_dict() == before
    assert b.merge(Deposit("c:6", "c", [(2, 1)], [50.0], 0)) is True  # clamped: at most one fresh deposit
    assert b.tau(1, 2) <= 100.0


def test_seen_ids_are_bounded():
    t = PheromoneTable(PheromoneParams(max_seen=3), owner="x")
    for k in range(10):
        t.merge(Deposit(f"y:{k}", "y", [(0, 1)], [0.1], 0))
    assert len(t._seen) == 3


# ---- properties ---------------------------------------------------------------------------------
edge = st.tuples(st.integers(0, 6), st.integers(0, 6)).filter(lambda e: e[0] != e[1])
amount = st.floats(0.0, 1.0, allow_nan=False)
deposits = st.lists(st.tuples(st.lists(edge, min_size=1, max_size=5), amount), min_size=1, max_size=8)
ops = st.lists(st.one_of(st.just("evap"), st.tuples(st.lists(edge, min_size=1, max_size=4), st.floats(0, 30))), max_size=40)


def _deposits(spec):
    return [Deposit(f"n:{k}", "n", es, [s] * len(es), 0.0) for k, (es, s) in enumerate(spec)]


@settings(max_examples=150, deadline=None)
@given(ops, st.booleans())
def test_tau_stays_in_bounds_and_finite(program, limiting):
    t = PheromoneTable(PheromoneParams(limiting=limiting))
    for op in program:
        if op == "evap":
            t.evaporate()
        else:
            es, hops = op
            path = [es[0][0]] + [e[1] for e in es]
            if all(a != b for a, b in zip(path, path[1:])):
                t.deposit(path, hops=hops)
    for v in t.as_dict().values():
        assert math.isfinite(v) and v >= 0.0
        if limiting:
            assert v <= 100.0


@settings(max_examples=150, deadline=None)
@given(deposits, st.randoms(use_true_random=False), st.booleans())
def test_merge_is_order_independent_and_idempotent(spec, rnd, limiting):
    deps = _deposits(spec)
    a, b = PheromoneTable(PheromoneParams(limiting=limiting)), PheromoneTable(PheromoneParams(limiting=limiting))
    a.set_tau(0, 1, 40.0)
    b.set_tau(0, 1, 40.0)
    for d in deps:
        a.merge(d)
    shuffled = deps[:]
    rnd.shuffle(shuffled)
    for d in shuffled + shuffled:  # every deposit twice: the second time changes nothing
        b.merge(d)
    assert a.as_dict() == b.as_dict()  # exact equality, not approx
    assert b.duplicates == len(deps)


# ---- scale: normalised aging, the array view, evaporation of hot edges only ----------------------
def test_normalised_hops_keep_a_long_straight_route_as_strong_as_a_short_one():
    from collabots_ros.core.pheromone import normalised_hops

    assert normalised_hops(55.0, 55.0) == 1.0 and normalised_hops(5.0, 5.0) == 1.0
    assert normalised_hops(110.0, 55.0) == 2.0
    t = PheromoneTable()
    d = t.deposit([0, 1], hops=normalised_hops(110.0, 55.0))
    assert d.amounts == [pytest.approx(0.81)]  # 0.9 ** 2, where path-length aging gives 0.9 ** 110
    assert t.tau(0, 1) == pytest.approx(0.81 * 33.0, rel=1e-9)
    with pytest.raises(ValueError):
        normalised_hops(0.0, 1.0)


def test_tau_array_and_evaporation_match_the_per_edge_rule():
    t = PheromoneTable()
    t.deposit([0, 1, 2], hops=1)
    t.set_tau(2, 3, 0.5)  # below the floor: evaporation lifts it to the floor, as before
    index = {(0, 1): 0, (1, 2): 1, (2, 3): 2, (3, 4): 3}
    before = t.tau_array(index, 4)
    assert before.tolist() == pytest.approx([29.7, 29.7, 1.0, 1.0])
    for _ in range(60):
        t.evaporate()
    assert t.tau_array(index, 4).tolist() == pytest.approx([1.0] * 4)
    assert t.as_dict()[(2, 3)] == pytest.approx(1.0)
    t.deposit([0, 1])
    assert t.tau(0, 1) == pytest.approx(1.0 + 0.33 * 99.0, rel=1e-9)  # from the floor, like every edge
