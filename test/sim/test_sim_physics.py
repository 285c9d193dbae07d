"""The pybullet World: drive limits, collisions, timeout, sensors, links, gap and slope."""
from __future__ import annotations

import copy
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import Scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
P = WorldParams()


def flat(positions: list[list[float]], obstacles: list[dict[str, Any]] | None = None, roughness: float = 0.0,
         targets: list[dict[str, Any]] | None = None, spacing: float = 0.165) -> Scenario:
    return Scenario.from_dict({
        "name": "flat", "arena": {"width": 4.0, "height": 4.0},
        "terrain": {"roughness": roughness, "resolution": 16, "obstacles": obstacles or []},
        "targets": targets or [{"center": [3.5, 3.5], "radius": 0.3}],
        "robots": {"count": len(positions), "positions": positions, "min_spacing": spacing},
    }, source="flat")


def world(sc: Scenario, yaws: list[float] | None = None, **kw: Any) -> World:
    w = World(sc, WorldParams(**kw))
    w.spawn_robots(yaws if yaws is not None else [0.0] * sc.robots.count)
    w.step(round(0.2 / w.params.time_step))  # settle
    return w


def drive(w: World, cmds: dict[int, tuple[float, float]], seconds: float, rate: float = 10.0) -> Iterator[float]:
    """Send commands at `rate` Hz for `seconds`; yields sim time after every physics step."""
    per = round(1.0 / (rate * w.params.time_step))
    for k in range(round(seconds / w.params.time_step)):
        if k % per == 0:
            for rid, (v, om) in cmds.items():
                w.set_command(rid, v, om)
        w.step()
        yield w.sim_time


def speed(w: World, rid: int) -> float:
    gt = w.ground_truth(rid)
    return math.hypot(gt[3], gt[4])


def test_robot_moves_at_commanded_speed_within_accel_limit() -> None:
    with world(flat([[1.0, 2.0]])) as w:
        x0 = w.ground_truth(0)[0]
        t0 = w.sim_time
        peak_early = 0.0
        for t in drive(w, {0: (1.0, 0.0)}, 3.0):  # 1.0 m/s is clipped to max_speed 0.25
            if t - t0 <= 0.25:  # a <= 0.5 m/s^2: at most 0.125 m/s after 0.25 s
                peak_early = max(peak_early, speed(w, 0))
        assert peak_early <= P.max_accel * 0.25 + 0.01
        assert speed(w, 0) == pytest.approx(P.max_speed, abs=0.01)
        # ramp 0.5 s (covers 0.0625 m) then 2.5 s at 0.25 m/s: 0.6875 m
        assert w.ground_truth(0)[0] - x0 == pytest.approx(0.6875, abs=0.03)
        assert abs(w.ground_truth(0)[1] - 2.0) < 0.02  # straight


def test_turn_rate_and_alpha_limit() -> None:
    with world(flat([[2.0, 2.0]])) as w:
        rates = [w.ground_truth(0)[5] for _ in drive(w, {0: (0.0, 5.0)}, 1.5)]
        k = round(0.25 / P.time_step)  # alpha <= 4 rad/s^2: <= 1 rad/s after 0.25 s
        assert max(rates[:k]) <= P.max_alpha * 0.25 + 0.1
        assert rates[-1] == pytest.approx(P.max_omega, abs=0.05)  # 5 rad/s clipped to 2
        x, y = w.ground_truth(0)[:2]
        assert math.hypot(x - 2.0, y - 2.0) < 0.02  # turning on the spot


def test_rough_terrain_drive_still_tracks() -> None:
    with world(flat([[0.6, 2.0]], roughness=0.005)) as w:
        x0 = w.ground_truth(0)[0]
        list(drive(w, {0: (0.25, 0.0)}, 4.0))
        assert w.ground_truth(0)[0] - x0 == pytest.approx(0.0625 + 3.5 * 0.25, abs=0.08)
        idle = w.ground_truth(0)
        list(drive(w, {0: (0.0, 0.0)}, 2.0))  # PI wheels: no creep on the bumps
        assert math.hypot(w.ground_truth(0)[0] - idle[0], w.ground_truth(0)[1] - idle[1]) < 0.08
        gt = w.ground_truth(0)
        assert math.hypot(gt[3], gt[4]) < 0.01 and abs(gt[5]) < 0.02


def test_command_timeout_stops_robot() -> None:
    with world(flat([[0.8, 1.0], [0.8, 3.0]])) as w:
        list(drive(w, {0: (0.25, 0.0), 1: (0.25, 0.0)}, 1.0))
        assert speed(w, 0) == pytest.approx(0.25, abs=0.02)
        # robot 0's node dies; robot 1 keeps commanding
        # its last command was sent 0.1 s before the end of that second
        list(drive(w, {1: (0.25, 0.0)}, 0.35))
        assert speed(w, 0) == pytest.approx(0.25, abs=0.01)  # 0.45 s silent: not yet timed out (0.5 s)
        assert w.commanded_ids() == [0, 1]
        list(drive(w, {1: (0.25, 0.0)}, 0.7))  # timeout, then 0.5 s braking at max_accel
        assert w.commanded_ids() == [1]
        assert speed(w, 0) < 0.01
        assert speed(w, 1) == pytest.approx(0.25, abs=0.02)
        x_stop = w.ground_truth(0)[0]
        list(drive(w, {1: (0.0, 0.0)}, 0.5))
        assert abs(w.ground_truth(0)[0] - x_stop) < 0.005


def test_explicit_stale_stamp_times_out_immediately() -> None:
    with world(flat([[1.0, 2.0]])) as w:
        w.set_command(0, 0.25, 0.0, stamp=w.sim_time - 1.0)  # sent a second ago: already stale
        w.step(round(0.5 / P.time_step))
        assert speed(w, 0) < 0.005


def test_robots_collide_head_on() -> None:
    with world(flat([[1.4, 2.0], [2.6, 2.0]]), yaws=[0.0, math.pi]) as w:
        closest = 9.0
        for _ in drive(w, {0: (0.25, 0.0), 1: (0.25, 0.0)}, 6.0):
            a, b = w.position3(0), w.position3(1)
            closest = min(closest, float(np.hypot(*(a - b)[:2])))
        assert closest > 2 * 0.074 - 0.005  # the octagon's inscribed radius is 0.074 m
        assert w.ground_truth(0)[0] < w.ground_truth(1)[0]  # did not pass through


def test_robot_stops_at_obstacle_and_wall() -> None:
    box = [{"shape": "box", "center": [2.0, 2.0], "size": [0.4, 1.0], "height": 0.2}]
    with world(flat([[1.0, 2.0], [1.0, 0.5]], obstacles=box), yaws=[0.0, -math.pi / 2]) as w:
        xs = [w.ground_truth(0)[0] for _ in drive(w, {0: (0.25, 0.0), 1: (0.25, 0.0)}, 6.0)]
        assert max(xs) < 1.8 - 0.074 + 0.005  # box face at x = 1.8
        assert max(xs) > 1.8 - 0.08 - 0.02  # and it really got there
        assert 0.07 < w.ground_truth(1)[1] < 0.1  # the south wall is at y = 0


def test_light_falls_off_with_distance() -> None:
    tgt = [{"center": [3.5, 2.0], "radius": 0.3, "light": {"intensity": 1.0, "d0": 1.0, "height": 0.3}}]
    with world(flat([[3.0, 2.0], [2.0, 2.0], [0.5, 2.0]], targets=tgt), light_noise=0.0) as w:
        rng = np.random.default_rng(0)
        vals = [w.light(i, rng) for i in range(3)]
        assert vals[0] > vals[1] > vals[2] > 0
        for i, v in enumerate(vals):
            top = w.position3(i)[2] + P.robot_height / 2  # sensor on the body's top
            d = math.hypot(3.5 - w.ground_truth(i)[0], 0.3 - top)
            assert v == pytest.approx(1.0 / (1.0 + d * d), rel=1e-3)  # I = I0 / (1 + (d/d0)^2)
        assert w.light(2, rng) == vals[2]  # light_noise = 0 is exact
    with world(flat([[0.5, 2.0]], targets=tgt)) as w:
        rng = np.random.default_rng(3)
        samples = np.array([w.light(0, rng) for _ in range(400)])
        assert samples.std() == pytest.approx(P.light_noise, rel=0.2) and (samples >= 0).all()


def test_ground_sensor_only_inside_target() -> None:
    tgt = [{"center": [2.0, 2.0], "radius": 0.4}]
    with world(flat([[2.0, 2.0], [2.3, 2.1], [2.5, 2.0], [1.0, 1.0]], targets=tgt)) as w:
        assert [w.ground(i) for i in range(4)] == [True, True, False, False]


def test_proximity_sees_obstacle_and_robot_at_right_range() -> None:
    box = [{"shape": "box", "center": [1.6, 2.0], "size": [0.4, 1.0], "height": 0.2}]
    with world(flat([[1.0, 2.0], [0.7, 2.0]], obstacles=box), yaws=[0.0, 0.0]) as w:
        rng = np.random.default_rng(0)
        r = w.proximity(0, rng)
        assert r.shape == (8,) and w.ray_angles[0] == 0.0
        x = w.ground_truth(0)[0]
        face = 1.4 - (x + P.robot_radius + 0.002)  # ray 0 from the body edge to the box face
        assert r[0] == pytest.approx(face, abs=4 * P.proximity_noise)
        # ray 4 (behind) sees robot 1: its octagon face lies 0.074..0.08 m from its centre
        gap = x - w.ground_truth(1)[0] - P.robot_radius - 0.002
        assert gap - 0.08 - 0.02 < r[4] < gap - 0.074 + 0.02
        assert r[2] == P.proximity_range and r[6] == P.proximity_range  # nothing sideways
        many = w.proximity_many([0, 1], rng)
        assert many.shape == (2, 8) and many[1][0] < 0.2  # robot 1 sees robot 0 ahead


def test_attach_refuses_distant_robots_with_reason() -> None:
    with world(flat([[1.0, 2.0], [1.5, 2.0], [1.0, 2.17]])) as w:
        ok, reason = w.attach(0, 1)
        assert not ok and reason == "robots 0 and 1 are 0.50 m apart; contact range is 0.19 m"
        assert w.links() == set()
        assert w.attach(0, 0) == (False, "robot 0 cannot attach to itself")
        assert w.attach(0, 7)[0] is False
        ok, reason = w.attach(2, 0)
        assert ok, reason
        assert w.links() == {(0, 2)}
        assert w.attach(0, 2) == (False, "robots 0 and 2 are already linked")


def test_joined_bodies_move_together_and_detach_frees_them() -> None:
    with world(flat([[1.0, 2.0], [1.0, 2.17]]), yaws=[0.0, 0.0]) as w:
        assert w.attach(0, 1)[0]
        d0 = float(np.linalg.norm(w.position3(0) - w.position3(1)))
        # tug of war: 0 drives forward, 1 backwards; the link holds them at the same distance
        for _ in drive(w, {0: (0.25, 0.0), 1: (-0.25, 0.0)}, 1.5):
            assert abs(float(np.linalg.norm(w.position3(0) - w.position3(1))) - d0) < 0.005
        # both forward with a turn: they move as one body
        start = w.position3(0).copy()
        for _ in drive(w, {0: (0.2, 0.3), 1: (0.2, 0.3)}, 3.0):
            assert abs(float(np.linalg.norm(w.position3(0) - w.position3(1))) - d0) < 0.005
        assert float(np.linalg.norm(w.position3(0) - start)) > 0.4
        assert w.detach(1, 0) and w.links() == set() and not w.detach(0, 1)
        list(drive(w, {0: (0.25, 0.0), 1: (-0.25, 0.0)}, 2.0))
        assert float(np.linalg.norm(w.position3(0) - w.position3(1))) > d0 + 0.3


def test_remove_robot_drops_links() -> None:
    with world(flat([[1.0, 2.0], [1.0, 2.17], [1.0, 2.34]])) as w:
        assert w.attach(0, 1)[0] and w.attach(1, 2)[0]
        w.remove_robot(1)
        assert w.links() == set() and w.robot_ids == [0, 2]
        with pytest.raises(ValueError, match="robot_id 1: no such robot"):
            w.set_command(1, 0.1, 0.0)
        w.step(10)
        assert not math.isnan(w.ground_truth_all()[2][0]) and math.isnan(w.ground_truth_all()[1][0])


def test_odometry_is_noisy_ground_truth() -> None:
    with world(flat([[1.0, 2.0]])) as w:
        rng = np.random.default_rng(5)
        gt = np.array(w.ground_truth(0))
        err = np.array([np.array(w.odometry(0, rng)) - gt for _ in range(500)])
        assert np.abs(err.mean(axis=0)).max() < 0.003
        assert err[:, 0].std() == pytest.approx(P.odom_noise, rel=0.15)


def _from_yaml(name: str, positions: list[list[float]], **zone: Any) -> Scenario:
    d = yaml.safe_load((SCENARIOS / name).read_text())
    d = copy.deepcopy(d)
    d["robots"] = {"count": len(positions), "positions": positions, "min_spacing": 0.165}
    d["terrain"]["difficult_zones"][0].update(zone)
    return Scenario.from_dict(d, source=name)


def test_single_robot_cannot_cross_gap() -> None:
    sc = _from_yaml("gap.yaml", [[2.4, 1.5]])
    far = sc.terrain.difficult_zones[0].extent()[1]  # far lip, x = 3.1
    with world(sc) as w:
        list(drive(w, {0: (0.25, 0.0)}, 10.0))
        x, _, z = w.position3(0)
        assert x < far + P.robot_radius and z < -0.03  # it dropped into the trench and stayed there


def test_chain_of_three_linked_robots_bridges_gap() -> None:
    sc = _from_yaml("gap.yaml", [[2.4, 1.5], [2.23, 1.5], [2.06, 1.5]])
    far = sc.terrain.difficult_zones[0].extent()[1]
    with world(sc) as w:
        assert w.attach(0, 1)[0] and w.attach(1, 2)[0]
        lowest = 1.0
        for _ in drive(w, {i: (0.25, 0.0) for i in range(3)}, 7.0):
            lowest = min(lowest, min(float(w.position3(i)[2]) for i in range(3)))
        assert all(w.ground_truth(i)[0] > far + P.robot_radius for i in range(3))  # all on the far side
        assert lowest > 0.0  # nobody dropped in


def test_single_robot_cannot_climb_slope_but_climbs_a_gentle_one() -> None:
    steep = _from_yaml("slope.yaml", [[2.2, 1.5]])
    top = steep.terrain.difficult_zones[0].extent()[1]  # ramp top edge, x = 3.5
    with world(steep) as w:
        list(drive(w, {0: (0.25, 0.0)}, 10.0))
        assert w.ground_truth(0)[0] < top - 0.5  # stuck at the ramp's foot
    gentle = _from_yaml("slope.yaml", [[2.2, 1.5]], angle_deg=12.0)
    with world(gentle) as w:
        list(drive(w, {0: (0.25, 0.0)}, 10.0))
        assert w.ground_truth(0)[0] > top + 0.2  # the same robot on 12 deg reaches the plateau


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="WorldParams.robot_mass: must be > 0"):
        WorldParams(robot_mass=0)
    with pytest.raises(ValueError, match="WorldParams.time_step: must be <= 0.02"):
        WorldParams(time_step=0.1)
    with pytest.raises(ValueError, match="WorldParams.proximity_rays"):
        WorldParams(proximity_rays=2.5)
    with pytest.raises(ValueError, match="robots.min_spacing: must be >= 2\\*robot_radius"):
        World(flat([[1.0, 1.0], [1.2, 1.0]], spacing=0.15))
    with world(flat([[1.0, 1.0]])) as w:
        with pytest.raises(ValueError, match="must be finite"):
            w.set_command(0, float("nan"), 0.0)
        with pytest.raises(ValueError, match="already spawned"):
            w.spawn_robots()


def test_no_straight_run_stalls_on_rough_ground() -> None:
    """perimeter8's 3 mm roughness: a robot driven straight never stops dead on a terrain vertex.

    The first start is where a 45-deg-chamfered body stopped for good (x = 3.41, a probing finder
    stalled there over the runtime); the others are random. Progress is judged away from the walls.
    """
    import dataclasses

    from collabots_ros.sim.scenario import load_scenario

    sc = load_scenario(str(Path(__file__).resolve().parents[1] / "data" / "perimeter8.yaml"))
    rng = np.random.default_rng(7)
    starts = [(3.25, 3.14, 0.0), (0.62, 2.7, 0.72)] + [
        (float(x), float(y), float(a)) for x, y, a in zip(rng.uniform(0.5, 3.5, 10), rng.uniform(0.5, 3.5, 10),
                                                         rng.uniform(-math.pi, math.pi, 10))]
    for x0, y0, yaw in starts:
        robots = dataclasses.replace(sc.robots, count=1, positions=[(x0, y0)])
        w = World(dataclasses.replace(sc, robots=robots), WorldParams())
        try:
            w.spawn_robots([yaw])
            last = w.ground_truth(0)[:2]
            for k in range(120 * 5):
                w.set_command(0, 0.15, 0.0)
                w.step(1)
                if k % 60 == 59:  # every 0.5 s: at 0.15 m/s a free robot covers 7.5 cm
                    g = w.ground_truth(0)[:2]
                    if 0.25 < g[0] < 3.75 and 0.25 < g[1] < 3.75 and k > 120:
                        step = math.hypot(g[0] - last[0], g[1] - last[1])
                        assert step > 0.04, f"start {(x0, y0, yaw)}: stalled at {g} ({step:.3f} m in 0.5 s)"
                    last = g
        finally:
            w.close()


def test_cliff_sensor_reads_floor_not_drop_at_a_wall() -> None:
    """A robot pressed against an arena wall reads the floor at the wall's foot, not a drop."""
    import dataclasses

    from collabots_ros.sim.scenario import load_scenario

    sc = load_scenario(str(Path(__file__).resolve().parents[1] / "data" / "perimeter8.yaml"))
    for x0, y0, yaw in [(0.1, 2.0, math.pi), (3.9, 2.0, 0.0), (2.0, 0.1, -math.pi / 2), (2.0, 3.9, math.pi / 2)]:
        robots = dataclasses.replace(sc.robots, count=1, positions=[(x0, y0)])
        w = World(dataclasses.replace(sc, robots=robots), WorldParams())
        try:
            w.spawn_robots([yaw])
            w.step(10)
            assert w.cliff(0) < 0.01, f"robot at {(x0, y0)} facing the wall reads a {w.cliff(0):.3f} m drop"
        finally:
            w.close()


def test_batched_sensors_read_what_the_single_robot_calls_read() -> None:
    tgt = [{"center": [2.0, 2.0], "radius": 0.4}]
    with world(flat([[2.0, 2.0], [1.0, 1.0], [3.0, 1.2]], targets=tgt), yaws=[0.3, -2.0, 2.5]) as w:
        list(drive(w, {0: (0.2, 0.5), 1: (0.1, -0.4), 2: (0.25, 0.0)}, 0.5))
        ids = w.robot_ids
        one, many = np.random.default_rng(4), np.random.default_rng(4)  # the same noise, drawn in the same order
        np.testing.assert_allclose(w.odometry_many(ids, many), [w.odometry(r, one) for r in ids], atol=1e-12)
        np.testing.assert_allclose(w.light_many(ids, many), [w.light(r, one) for r in ids], atol=1e-12)
        assert w.ground_many(ids).tolist() == [w.ground(r) for r in ids] == [True, False, False]
        np.testing.assert_allclose(w.ground_truth_all(), [w.ground_truth(r) for r in ids], atol=1e-12)
        assert w.odometry_many([], one).shape == (0, 6) and w.light_many([], one).shape == (0,)
        with pytest.raises(ValueError, match="robot_id 7: no such robot"):
            w.light_many([0, 7], one)


def test_bodies_are_read_once_per_step_whatever_is_sensed(monkeypatch: pytest.MonkeyPatch) -> None:
    import pybullet

    reads: list[int] = []
    real = pybullet.getBasePositionAndOrientation
    monkeypatch.setattr(pybullet, "getBasePositionAndOrientation", lambda b, **k: reads.append(b) or real(b, **k))
    with world(flat([[1.0, 1.0], [2.0, 2.0]])) as w:
        rng = np.random.default_rng(0)
        w.ground_truth_all()
        for _ in range(3):
            w.set_command(0, 0.2, 0.0)
            w.set_command(1, 0.0, 1.0)
            reads.clear()
            w.step(1)  # the drive law uses the read the sensors made after the last step
            before = w.ground_truth_all().copy()
            w.odometry_many(w.robot_ids, rng), w.light(0, rng), w.proximity_many([0, 1], rng), w.cliff_many([1])
            w.ground(1), w.position3(0), w.ground_truth(1)
            assert sorted(reads) == sorted(int(b) for b in w._bodies)  # one read of each, shared by all
        w.step(1)
        assert not np.array_equal(w.ground_truth_all()[:, :3], before[:, :3])  # and a new read after a step


@pytest.mark.parametrize("every", [1, 2])
def test_drive_law_every_few_steps_tracks_the_same_motion(every: int) -> None:
    """The law run every `every` physics steps, its forces held in between, drives and turns like every step."""
    with world(flat([[1.0, 2.0], [2.0, 1.0]]), drive_every=every) as w:
        x0 = w.ground_truth(0)[0]
        list(drive(w, {0: (0.25, 0.0), 1: (0.0, 1.5)}, 3.0))
        assert w.ground_truth(0)[0] - x0 == pytest.approx(0.6875, abs=0.03)  # 0.5 s ramp, then 0.25 m/s
        assert speed(w, 0) == pytest.approx(P.max_speed, abs=0.01)
        assert w.ground_truth(1)[5] == pytest.approx(1.5, abs=0.05) and speed(w, 1) < 0.01
        list(drive(w, {1: (0.0, 1.5)}, 1.2))  # robot 0 silent: it times out and brakes
        assert speed(w, 0) < 0.01 and w.commanded_ids() == [1]
    with pytest.raises(ValueError, match="WorldParams.drive_every"):
        WorldParams(drive_every=0)
