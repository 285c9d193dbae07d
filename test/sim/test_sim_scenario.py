"""Scenario validation: every error names its key path; all shipped scenarios load."""
from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from collabots_ros.sim.scenario import GapZone, Scenario, ScenarioError, SlopeZone, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"

BASE: dict[str, Any] = {
    "name": "t",
    "seed": 4,
    "arena": {"width": 4.0, "height": 3.0},
    "terrain": {
        "roughness": 0.002,
        "resolution": 16,
        "obstacles": [{"shape": "box", "center": [2.0, 2.0], "size": [0.4, 0.4]}],
        "difficult_zones": [{"kind": "gap", "center": [3.0, 1.5], "width": 0.2, "length": 3.0, "depth": 0.1,
                             "axis": "x"}],
    },
    "targets": [{"center": [3.5, 1.0], "radius": 0.3}],
    "robots": {"count": 3, "start": {"center": [1.0, 1.0], "radius": 0.5}},
}


def mutate(fn: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    d = copy.deepcopy(BASE)
    fn(d)
    return d


def test_shipped_scenarios_load_and_place_robots() -> None:
    files = sorted(SCENARIOS.glob("*.yaml"))
    assert {f.stem for f in files} >= {"default", "small", "gap", "slope"}
    for f in files:
        sc = load_scenario(f)
        assert sc.source == f.name
        pts = sc.start_positions()
        assert pts.shape == (sc.robots.count, 2)
        assert (pts >= 0).all() and (pts[:, 0] <= sc.arena.width).all() and (pts[:, 1] <= sc.arena.height).all()
        d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
        assert d[np.triu_indices(len(pts), 1)].min() >= sc.robots.min_spacing


def test_default_scenario_matches_its_documentation() -> None:
    sc = load_scenario(SCENARIOS / "default.yaml")
    assert (sc.arena.width, sc.arena.height) == (6.0, 6.0)
    assert sc.robots.count == 12 and sc.targets[0].radius == 0.5
    assert sc.terrain.obstacles and 0 < sc.terrain.roughness <= 0.01
    gap = load_scenario(SCENARIOS / "gap.yaml").terrain.difficult_zones[0]
    assert isinstance(gap, GapZone) and gap.width > 0.16  # wider than one body (2 * 0.08 m)
    slope = load_scenario(SCENARIOS / "slope.yaml").terrain.difficult_zones[0]
    assert isinstance(slope, SlopeZone) and slope.angle_deg > 17.8  # the one-robot climb limit


def test_defaults_fill_in() -> None:
    sc = Scenario.from_dict({"name": "m", "targets": [{"center": [1, 1], "radius": 0.5}],
                             "robots": {"count": 1, "start": {"center": [4, 4], "radius": 0.3}}})
    assert sc.seed == 0 and sc.arena.width == 8.0 and sc.terrain.resolution == 64
    assert sc.terrain.roughness == 0.005 and sc.robots.min_spacing == 0.25
    assert sc.targets[0].light.intensity == 1.0 and sc.targets[0].light.d0 == 1.0
    assert sc.targets[0].light.height == 0.3


def test_documented_example_message_exactly(tmp_path: Path) -> None:
    f = tmp_path / "default.yaml"
    f.write_text((SCENARIOS / "default.yaml").read_text().replace("radius: 0.5\n", "radius: -1\n"))
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    assert str(e.value) == "scenario default.yaml: targets[0].radius: must be > 0 (got -1)"
    assert isinstance(e.value, ValueError)


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def fn(d: dict[str, Any]) -> None:
        keys = path.split(".")
        node: Any = d
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        if value is _DEL:
            del node[last]
        else:
            node[int(last) if last.isdigit() else last] = value
    return fn


_DEL = object()

CASES = [
    (_set("foo", 1), "foo: unknown key"),
    (_set("arena.depth", 1), "arena.depth: unknown key"),
    (_set("name", _DEL), "name: required key missing"),
    (_set("name", 3), "name: must be a non-empty string"),
    (_set("seed", "x"), "seed: must be an integer (got 'x')"),
    (_set("seed", -1), "seed: must be in 0..4294967295 (got -1)"),
    (_set("arena.width", True), "arena.width: must be a number (got True)"),
    (_set("arena.height", 0), "arena.height: must be > 0 (got 0)"),
    (_set("terrain.roughness", -0.1), "terrain.roughness: must be >= 0 (got -0.1)"),
    (_set("terrain.resolution", 4), "terrain.resolution: must be in 8..512 (got 4)"),
    (_set("terrain.resolution", 16.0), "terrain.resolution: must be an integer (got 16.0)"),
    (_set("terrain.obstacles", {"a": 1}), "terrain.obstacles: must be a list"),
    (_set("terrain.obstacles.0.shape", "cone"), "terrain.obstacles[0].shape: must be one of box|cylinder"),
    (_set("terrain.obstacles.0.size", _DEL), "terrain.obstacles[0].size: required key missing"),
    (_set("terrain.obstacles.0.size", [0.4, -1]), "terrain.obstacles[0].size[1]: must be > 0 (got -1)"),
    (_set("terrain.obstacles.0.radius", 0.2), "terrain.obstacles[0].radius: unknown key"),
    (_set("terrain.obstacles.0.center", [9, 1]), "terrain.obstacles[0].center: must lie inside the arena"),
    (_set("terrain.obstacles.0.center", [1]), "terrain.obstacles[0].center: must be a list [x, y]"),
    (_set("terrain.obstacles.0.height", 0), "terrain.obstacles[0].height: must be > 0 (got 0)"),
    (_set("terrain.difficult_zones.0.axis", "z"), "terrain.difficult_zones[0].axis: must be one of x|y"),
    (_set("terrain.difficult_zones.0.kind", "hole"), "terrain.difficult_zones[0].kind: must be one of gap|slope"),
    (_set("terrain.difficult_zones.0.angle_deg", 10), "terrain.difficult_zones[0].angle_deg: unknown key"),
    (_set("terrain.difficult_zones.0.depth", 0), "terrain.difficult_zones[0].depth: must be > 0 (got 0)"),
    (_set("terrain.difficult_zones.0.width", "wide"), "terrain.difficult_zones[0].width: must be a number"),
    (_set("terrain.difficult_zones.0.center", [1, 5]),
     "terrain.difficult_zones[0].center: must lie inside the arena"),
    (_set("targets", []), "targets: must list at least one target"),
    (_set("targets", _DEL), "targets: required key missing"),
    (_set("targets.0.radius", 0), "targets[0].radius: must be > 0 (got 0)"),
    (_set("targets.0.center", [1, 3.5]), "targets[0].center: must lie inside the arena [0, 4] x [0, 3] (got [1, 3.5])"),
    (_set("targets.0.light", {"d0": 0}), "targets[0].light.d0: must be > 0 (got 0)"),
    (_set("targets.0.light", {"colour": "red"}), "targets[0].light.colour: unknown key"),
    (_set("robots.count", 0), "robots.count: must be in 1..1024 (got 0)"),
    (_set("robots.count", 1025), "robots.count: must be in 1..1024 (got 1025)"),
    (_set("robots.start", _DEL), "robots.start: required key missing"),
    (_set("robots.start.radius", -2), "robots.start.radius: must be > 0 (got -2)"),
    (_set("robots.min_spacing", 0), "robots.min_spacing: must be > 0 (got 0)"),
    (_set("robots.positions", [[1, 1]]), "robots.positions: must list exactly count=3 positions (got 1)"),
    (_set("robots.positions", [[1, 1], [5, 1], [1, 2]]), "robots.positions[1]: must lie inside the arena"),
    (_set("robots.positions", [[1, 1], [1.1, 1], [1, 2]]),
     "robots.positions[1]: is 0.100 m from robots.positions[0]; min_spacing is 0.25"),
    (_set("robots.positions", [[1, 1], [2, 2], [1, 2]]), "robots.positions[1]: overlaps terrain.obstacles[0]"),
    (_set("robots.start.radius", 0.1), "robots.start: cannot place 3 robots 0.25 m apart"),
    (_set("robots", 3), "robots: must be a mapping (got int)"),
]


@pytest.mark.parametrize("fn, expected", CASES, ids=[c[1].split(":")[0] for c in CASES])
def test_errors_name_the_key_path(fn: Callable[[dict[str, Any]], None], expected: str) -> None:
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(mutate(fn), source="t.yaml")
    msg = str(e.value)
    assert msg.startswith("scenario t.yaml: "), msg
    assert expected in msg, msg
    assert "\n" not in msg


def test_top_level_and_yaml_errors(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="top level must be a mapping"):
        Scenario.from_dict([1, 2], source="x")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match=r"^scenario bad\.yaml: invalid YAML at line"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="scenario missing.yaml: cannot read file"):
        load_scenario(tmp_path / "missing.yaml")


def test_scenario_is_frozen_and_positions_deterministic() -> None:
    sc = Scenario.from_dict(copy.deepcopy(BASE))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.name = "other"  # type: ignore[misc]
    a, b = sc.start_positions(), sc.start_positions()
    np.testing.assert_array_equal(a, b)
    other = Scenario.from_dict(mutate(_set("seed", 5)))
    assert not np.allclose(a, other.start_positions())
    # sampled starts stay in the disc (plus nothing) and off the obstacle
    assert (np.hypot(a[:, 0] - 1.0, a[:, 1] - 1.0) <= 0.5 + 1e-9).all()


def test_explicit_positions_are_used_verbatim() -> None:
    sc = Scenario.from_dict(mutate(_set("robots.positions", [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])))
    np.testing.assert_array_equal(sc.start_positions(), [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])


def test_zone_geometry() -> None:
    gap = GapZone(center=(3.0, 1.5), width=0.2, length=3.0, depth=0.1, axis="x")
    assert gap.extent() == pytest.approx((2.9, 3.1, 0.0, 3.0))
    slope = SlopeZone(center=(2.0, 1.0), width=2.0, length=1.0, angle_deg=45.0, axis="y")
    assert slope.extent() == pytest.approx((1.0, 3.0, 0.5, 1.5))
    assert slope.rise == pytest.approx(1.0)  # h = length * tan(45 deg)


def test_scaled_scenario_keeps_its_density_and_its_shape() -> None:
    """swarm --scale-arena: every length times sqrt(n / count); bodies, heights and sensors as they were."""
    import math

    import yaml

    from collabots_ros.sim.scenario import scaled_scenario_dict
    path = SCENARIOS / "large.yaml"
    raw = yaml.safe_load(path.read_text())
    base = load_scenario(path)
    for n in (10, 50, 200):
        sc = Scenario.from_dict(scaled_scenario_dict(raw, path.name, n), path.name)
        k = math.sqrt(n / base.robots.count)
        assert sc.robots.count == n and sc.name == f"large-{n}"
        assert math.isclose(sc.arena.width * sc.arena.height / n, base.arena.width * base.arena.height / 200)
        t, t0 = sc.targets[0], base.targets[0]
        assert math.isclose(t.radius, k * t0.radius) and math.isclose(t.light.d0, k * t0.light.d0)
        assert all(math.isclose(a, k * b) for a, b in zip(t.center, t0.center))
        assert t.light.intensity == t0.light.intensity and sc.robots.min_spacing == base.robots.min_spacing
        for o, o0 in zip(sc.terrain.obstacles, base.terrain.obstacles):
            assert o.height == o0.height and math.isclose(o.center[0], k * o0.center[0])
        assert len(sc.start_positions()) == n
    same = Scenario.from_dict(scaled_scenario_dict(raw, path.name, 200), path.name)  # its own count: itself
    assert (same.arena, same.targets, same.robots, same.terrain) == (base.arena, base.targets, base.robots, base.terrain)
    gap = SCENARIOS / "gap.yaml"
    with pytest.raises(ScenarioError, match="difficult zones"):
        scaled_scenario_dict(yaml.safe_load(gap.read_text()), gap.name, 10)
    fixed = dict(raw, robots={"count": 2, "positions": [[1.0, 1.0], [2.0, 2.0]]})
    with pytest.raises(ScenarioError, match="fixed start positions"):
        scaled_scenario_dict(fixed, "fixed.yaml", 4)


def test_scale_arena_gives_every_node_the_scaled_file(tmp_path: Path) -> None:
    from collabots_ros.launcher.config import RunConfig, UsageError
    from collabots_ros.launcher.plan import RunPlan
    plan = RunPlan(RunConfig(scenario="large", robots=20, scale_arena=True, out=str(tmp_path / "o")).checked())
    written = tmp_path / "o" / "scenario.yaml"
    assert plan.scenario_path == str(written) and load_scenario(written).robots.count == 20
    assert f"scenario:={written}" in plan.world_command() and plan.scenario.arena.width < 8.0
    width = f"arena_width:={plan.scenario.arena.width}"
    assert all(width in cmd for _, _, cmd in plan.robot_commands())  # the robots map the scaled arena
    with pytest.raises(UsageError, match="needs --robots"):
        RunConfig(scenario="large", scale_arena=True).checked()
    # the count is checked against the scaled scenario: 1000 do not fit large's own start disc, its scaled one holds them
    big = RunPlan(RunConfig(scenario="large", robots=1000, scale_arena=True, out=str(tmp_path / "big")).checked())
    assert big.n == 1000 and load_scenario(tmp_path / "big" / "scenario.yaml").robots.count == 1000
