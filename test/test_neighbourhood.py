"""Who a robot hears: the filter box, the distance check, chirp de-duplication, forgetting the silent."""
import math
from types import SimpleNamespace

import pytest

from collabots_ros.trust.neighbourhood import FilterBox, Neighbourhood, SeenChirps, drop_stale


def test_box_covers_the_comm_disc_until_the_robot_moves_past_the_margin():
    b = FilterBox(1.0, 0.3)
    assert b.needs_update(0.0, 0.0)
    b.recentre(2.0, 2.0)
    assert not b.needs_update(2.29, 1.71) and b.needs_update(2.31, 2.0)
    assert b.contains(2.0 + 1.29, 2.0) and not b.contains(2.0 + 1.31, 2.0)


def test_resize_validates_and_forces_a_recentre():
    b = FilterBox(1.0, 0.3)
    b.recentre(2.0, 2.0)
    with pytest.raises(ValueError, match="comm_range"):
        b.resize(0.0, 0.3)
    with pytest.raises(ValueError, match="filter_margin"):
        b.resize(1.0, math.inf)
    assert (b.comm_range, b.margin, b.cx) == (1.0, 0.3, 2.0)  # a refused size changes nothing
    b.resize(2.0, 0.5)
    assert b.needs_update(2.0, 2.0) and b.recentre(2.0, 2.0)[:2] == ["-0.500000", "4.500000"]


def test_comm_range_change_applies_to_the_next_message():
    h = Neighbourhood(0, 1.0)
    assert not h.in_range(5, 1.5, 0.0, 0.0, 0.0, now=0.0)
    h.comm_range = 2.0
    assert h.in_range(5, 1.5, 0.0, 0.0, 0.0, now=0.1) and h.heard == {5} and h.out_of_range == 1


def test_a_chirp_is_taken_once_and_the_log_stays_bounded():
    s = SeenChirps(keep=10.0, limit=4)
    assert s.first((1, 1, 1, 0), 0.0) and not s.first((1, 1, 1, 0), 0.5)
    for k in range(2, 6):
        assert s.first((1, 1, k, 0), 20.0)
    assert len(s.seen) <= 4 and (1, 1, 1, 0) not in s.seen  # the old one forgotten once the log was full


def test_drop_stale_forgets_only_the_silent():
    n = {1: SimpleNamespace(stamp=0.0), 2: SimpleNamespace(stamp=3.5)}
    drop_stale(n, now=4.0, max_age=1.0)
    assert set(n) == {2}


def test_chirp_static_checks_kind_and_origin():
    from collabots_ros.trust.neighbourhood import Limits, check_chirp
    ok = (1, 1, 0.0, 0.0, 1.0, 1.0, 0.3, 1.0, Limits())
    assert check_chirp(*ok) is None and check_chirp(*ok, kind=2, hops=0) is None
    assert check_chirp(*ok, kind=7) == "unknown chirp kind"
    assert check_chirp(1, 2, *ok[2:], hops=0) == "hops-0 chirp not from its origin"
    assert check_chirp(1, 2, *ok[2:], hops=1) is None  # a relay of robot 2's call
