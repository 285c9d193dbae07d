"""The kinematic backend (sim/flat_world.py): contacts, rays, the drive's limits, closings, refusals, and the
same interface and noise as the pybullet World."""
from __future__ import annotations

import math

import numpy as np
import pytest

from collabots_ros.config_paths import find_scenario
from collabots_ros.sim import SimError
from collabots_ros.sim.backends import make_world, refusal
from collabots_ros.sim.flat_world import FlatWorld, close_pairs
from collabots_ros.sim.physics import World
from collabots_ros.sim.scenario import Scenario, load_scenario
from collabots_ros.sim.world_params import WorldParams

PR = WorldParams()
R = PR.robot_radius


def arena(positions, obstacles=(), events=(), roughness=0.0, side=4.0) -> Scenario:
    return Scenario.from_dict({
        "name": "flat", "arena": {"width": side, "height": side},
        "terrain": {"roughness": roughness, "resolution": 32, "obstacles": list(obstacles)},
        "targets": [{"center": [side - 0.5, side - 0.5], "radius": 0.3}],
        "robots": {"count": len(positions), "positions": [list(p) for p in positions], "min_spacing": 2 * R},
        "events": list(events),
    })


def drive(w, ids, v, omega, seconds):
    for _ in range(round(seconds / 0.1)):
        for rid in ids:
            w.set_command(rid, v, omega)
        w.step(12)


def test_close_pairs_matches_brute_force():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 5, (400, 2))
    i, j = close_pairs(xy, 0.3)
    got = set(zip(i.tolist(), j.tolist()))
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    want = {(a, b) for a in range(400) for b in range(a + 1, 400) if d[a, b] < 0.3}
    assert got == want and len(want) > 50


def test_a_crowd_pushed_together_never_overlaps_and_stays_in_the_arena():
    rng = np.random.default_rng(0)
    pts = [(0.5 + 0.2 * (k % 10), 0.5 + 0.2 * (k // 10)) for k in range(60)]
    w = FlatWorld(arena(pts, [{"shape": "cylinder", "center": [2.0, 2.0], "radius": 0.3}]))
    ids = w.spawn_robots([math.atan2(2.0 - y, 2.0 - x) for x, y in pts])  # all towards the pillar
    drive(w, ids, PR.max_speed, 0.0, 12.0)
    xy = w.ground_truth_all()[:, :2]
    i, j = close_pairs(xy, 2 * R - 0.003)
    assert len(i) == 0, "discs overlap by more than 3 mm"
    assert (np.hypot(xy[:, 0] - 2.0, xy[:, 1] - 2.0) >= 0.3 + R - 1e-6).all()
    assert (xy >= R - 1e-9).all() and (xy <= 4.0 - R + 1e-9).all()
    assert rng is not None


def test_a_blocked_robot_stops_and_its_odometry_says_so():
    w = FlatWorld(arena([(1.0, 1.0)], [{"shape": "box", "center": [1.5, 1.0], "size": [0.4, 2.0]}]))
    w.spawn_robots([0.0])
    drive(w, [0], PR.max_speed, 0.0, 6.0)
    x, y, yaw, vx, vy, om = w.ground_truth(0)
    assert x == pytest.approx(1.3 - R, abs=1e-6)  # against the box's face
    assert abs(vx) < 1e-6 and abs(vy) < 1e-6


def test_speed_follows_the_acceleration_limits_and_a_stale_command_brakes():
    w = FlatWorld(arena([(0.5, 2.0)], side=8.0))
    w.spawn_robots([0.0])
    w.set_command(0, PR.max_speed, 0.0)
    w.step(12)
    assert 0 < w.ground_truth(0)[3] <= PR.max_accel * 0.1 + 1e-9
    drive(w, [0], PR.max_speed, 0.0, 2.0)
    assert w.ground_truth(0)[3] == pytest.approx(PR.max_speed, rel=0.02)
    w.step(round(3.0 / PR.time_step))  # no command for 3 s: cmd_timeout, then braking at max_accel
    assert abs(w.ground_truth(0)[3]) < 1e-3
    assert w.commanded_ids() == []


def test_rays_read_walls_discs_boxes_and_cylinders_at_their_distance():
    obstacles = [{"shape": "box", "center": [2.0, 2.55], "size": [1.0, 0.3]},
                 {"shape": "cylinder", "center": [2.0 - 0.6, 2.0], "radius": 0.1}]
    w = FlatWorld(arena([(2.0, 2.0), (2.0 + 0.4, 2.0)], obstacles), WorldParams(proximity_noise=0.0))
    w.spawn_robots([0.0, 0.0])
    ranges = w.proximity_many([0], np.random.default_rng(0))[0]
    edge = R + 0.002  # the rays start just outside the hull
    n = len(ranges)
    assert ranges[0] == pytest.approx(0.4 - R - edge, abs=1e-9)  # ahead: robot 1's disc
    assert ranges[n // 4] == pytest.approx(0.4 - edge, abs=1e-9)  # left: the box's lower face
    assert ranges[n // 2] == pytest.approx(0.6 - 0.1 - edge, abs=1e-9)  # behind: the cylinder
    assert ranges[3 * n // 4] == PR.proximity_range  # right: 2 m of floor to the wall, beyond reach
    w2 = FlatWorld(arena([(0.3, 2.0)]), WorldParams(proximity_noise=0.0))
    w2.spawn_robots([math.pi])
    assert w2.proximity_many([0], np.random.default_rng(0))[0][0] == pytest.approx(0.3 - edge, abs=1e-9)


def test_a_closing_stands_up_at_its_time():
    ev = [{"at": 2.0, "close": {"shape": "box", "center": [2.6, 2.0], "size": [0.2, 1.0]}}]
    w = FlatWorld(arena([(2.0, 2.0)], events=ev), WorldParams(proximity_noise=0.0))
    w.spawn_robots([0.0])
    assert w.proximity_many([0], np.random.default_rng(0))[0][0] == PR.proximity_range
    w.step(round(2.0 / PR.time_step))
    assert [g.update(w.sim_time) for g in w.gates] == [True]
    assert w.proximity_many([0], np.random.default_rng(0))[0][0] == pytest.approx(0.5 - R - 0.002, abs=1e-9)


def test_the_same_commands_give_the_same_run():
    sc = load_scenario(find_scenario("default"))
    runs = []
    for _ in range(2):
        w, rng = FlatWorld(sc), np.random.default_rng(5)
        ids = w.spawn_robots()
        for _ in range(50):
            for rid in ids:
                w.set_command(rid, rng.uniform(0, PR.max_speed), rng.uniform(-1, 1))
            w.proximity_many(ids, rng)
            w.step(12)
        runs.append(w.ground_truth_all())
    assert np.array_equal(runs[0], runs[1])


def test_sensor_reads_match_the_pybullet_world_on_the_same_poses():
    """Odometry, light and ground come from the same formulas and draws: equal on equal poses at rest."""
    sc = arena([(1.0, 1.0), (3.5, 3.5), (2.0, 3.0)])
    flat, rigid = FlatWorld(sc), World(sc)
    try:
        for w in (flat, rigid):
            w.spawn_robots([0.3, 1.0, -2.0])
        ids = [0, 1, 2]
        a = flat.light_many(ids, np.random.default_rng(1))
        b = rigid.light_many(ids, np.random.default_rng(1))
        np.testing.assert_allclose(a, b, atol=2e-3)  # the rigid bodies rest a mm or two lower
        assert flat.ground_many(ids).tolist() == rigid.ground_many(ids).tolist() == [False, True, False]
        np.testing.assert_allclose(flat.odometry_many(ids, np.random.default_rng(2))[:, :3],
                                   rigid.odometry_many(ids, np.random.default_rng(2))[:, :3], atol=2e-3)
        assert flat.cliff_many(ids).tolist() == [0.0, 0.0, 0.0]
    finally:
        rigid.close()


def test_rough_floor_sets_the_height_and_links_are_refused():
    w = FlatWorld(arena([(1.0, 1.0), (1.2, 1.0)], roughness=0.005))
    w.spawn_robots([0.0, 0.0])
    z = w.position3(0)[2] - PR.robot_height / 2
    assert abs(z) <= 0.005 and z == pytest.approx(w.ground_height(1.0, 1.0))
    ok, why = w.attach(0, 1)
    assert not ok and "pybullet" in why and w.links() == set()


def test_backends_refuse_what_they_cannot_hold():
    gap = load_scenario(find_scenario("gap"))
    assert "difficult zones (gap)" in refusal("kinematic", gap)
    assert refusal("pybullet", gap) is None
    assert "unknown backend 'ode'" in refusal("ode", gap)
    with pytest.raises(SimError, match="difficult zones"):
        make_world("kinematic", gap, WorldParams())
    with pytest.raises(SimError, match="no GUI"):
        make_world("kinematic", load_scenario(find_scenario("default")), WorldParams(), gui=True)
