"""Scenario events (a passage closing mid-run): parsing, one-line errors, and the pybullet gate."""
from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import Closing, Scenario, ScenarioError, load_scenario
from test_sim_scenario import BASE, SCENARIOS

GATE = {"shape": "box", "center": [2.0, 1.0], "size": [0.2, 0.6], "height": 0.2}


def with_events(events: Any) -> dict[str, Any]:
    d = copy.deepcopy(BASE)
    d["events"] = events
    return d


def test_events_parse_in_time_order_and_default_to_none():
    sc = Scenario.from_dict(with_events([{"at": 30.0, "close": GATE}, {"at": 5, "close": dict(GATE, center=[1, 2])}]))
    assert [e.at for e in sc.events] == [5.0, 30.0]
    assert isinstance(sc.events[0], Closing) and sc.events[1].obstacle.size == (0.2, 0.6)
    assert Scenario.from_dict(copy.deepcopy(BASE)).events == ()
    closing = load_scenario(SCENARIOS / "closing.yaml")
    assert [(e.at, e.obstacle.center) for e in closing.events] == [(25.0, (2.0, 1.3))]
    assert load_scenario(SCENARIOS / "wall.yaml").events == ()


@pytest.mark.parametrize("events, expected", [
    ([{"at": 0, "close": GATE}], "scenario <dict>: events[0].at: must be > 0 (got 0)"),
    ([{"close": GATE}], "scenario <dict>: events[0].at: required key missing"),
    ([{"at": 3}], "scenario <dict>: events[0].close: required key missing"),
    ([{"at": 3, "close": GATE, "open": 1}], "scenario <dict>: events[0].open: unknown key (allowed: at, close)"),
    ([{"at": 3, "close": dict(GATE, center=[9.0, 1.0])}], "events[0].close.center: must lie inside the arena"),
    ({"at": 3}, "scenario <dict>: events: must be a list (got dict)"),
])
def test_event_errors_name_the_key_path(events, expected):
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(with_events(events))
    assert expected in str(e.value) and "\n" not in str(e.value)


def test_the_gate_is_under_the_floor_until_its_time_then_blocks_the_rays():
    d = with_events([{"at": 1.0, "close": {"shape": "box", "center": [2.0, 0.5], "size": [0.2, 0.8], "height": 0.2}}])
    d["terrain"] = {"roughness": 0.0, "resolution": 16}
    d["robots"] = {"count": 1, "positions": [[1.6, 0.5]]}
    with World(Scenario.from_dict(d), WorldParams()) as w:
        w.spawn_robots([0.0])  # facing +x, the gate 0.4 m ahead
        w.step(10)
        rng = np.random.default_rng(0)
        ahead = int(np.argmin(np.abs(w.ray_angles)))
        free = w.proximity(0, rng)[ahead]
        (gate,) = w.gates
        assert not gate.update(0.5) and not gate.closed
        assert gate.update(1.0) and gate.closed and not gate.update(2.0)
        w.step(2)
        blocked = w.proximity(0, rng)[ahead]
    assert free >= WorldParams().proximity_range - 0.02
    assert blocked == pytest.approx(0.4 - 0.1 - WorldParams().robot_radius, abs=0.03)
