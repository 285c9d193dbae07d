import logging
import math

import numpy as np
import pytest

from collabots_ros.core.pso import BENCHMARKS, Particle, PSOParams, pso_minimize, velocity_to_unicycle


def test_particle_update_matches_the_formula():
    params = PSOParams()
    p = Particle(2, params, np.random.default_rng(7))
    # replay the same generator: initial heading, then r1, r2
    g = np.random.default_rng(7)
    d = g.normal(size=2)
    v0 = d / np.linalg.norm(d) * 0.2 * g.uniform(0.5, 1.0)
    assert np.allclose(p.velocity, v0)
    x = np.array([1.0, 1.0])
    p.update(np.array([0.0, 0.0]), 5.0, None)  # first best at the origin
    v1 = params.w * v0  # p_best == x: no pull yet
    g.random(2), g.random(2)
    x_best, n_best = np.array([0.0, 0.0]), np.array([1.05, 1.0])
    v = p.update(x, 3.0, (n_best, 9.0))  # worse here: p_best stays at the origin
    r1, r2 = g.random(2), g.random(2)
    raw = params.w * v1 + params.c1 * r1 * (x_best - x) + params.c2 * r2 * (n_best - x)
    expected = raw * min(1.0, 0.2 / np.linalg.norm(raw))
    assert np.allclose(v, expected)
    assert np.linalg.norm(v) <= 0.2 + 1e-12
    best_x, best_f = p.best
    assert best_f == 5.0 and np.allclose(best_x, 0.0)


def test_particle_minimize_and_bad_input():
    p = Particle(2, PSOParams(v_max=1.0), np.random.default_rng(0), maximize=False)
    p.update(np.zeros(2), 2.0, None)
    p.update(np.ones(2), 1.0, None)
    assert p.best[1] == 1.0
    with pytest.raises(ValueError, match="fitness"):
        p.update(np.zeros(2), math.nan, None)
    with pytest.raises(ValueError, match="x must be"):
        p.update(np.zeros(3), 1.0, None)
    with pytest.raises(ValueError, match="v_max"):
        PSOParams(v_max=-1.0)


def test_velocity_to_unicycle_by_hand():
    assert velocity_to_unicycle(np.array([0.1, 0.0]), 0.0, 0.2, 1.0) == pytest.approx((0.1, 0.0))
    v, w = velocity_to_unicycle(np.array([0.3, 0.3]), math.pi / 4, 0.2, 1.0)
    assert (v, w) == pytest.approx((0.2, 0.0), abs=1e-12)
    v, w = velocity_to_unicycle(np.array([0.0, 0.2]), 0.0, 0.2, 1.0)  # 90 deg left: turn on the spot
    assert v == pytest.approx(0.0, abs=1e-12) and w == 1.0
    v, w = velocity_to_unicycle(np.array([-0.1, -1e-9]), 0.0, 0.2, 5.0, k_heading=1.0)  # behind: wrap
    assert v == 0.0 and w == pytest.approx(-math.pi, abs=1e-6)
    v, w = velocity_to_unicycle(np.array([0.1, 0.1]), 0.0, 0.2, 2.0, k_heading=2.0)
    assert v == pytest.approx(math.hypot(0.1, 0.1) * math.cos(math.pi / 4)) and w == pytest.approx(math.pi / 2)
    assert velocity_to_unicycle(np.zeros(2), 1.0, 0.2, 1.0) == (0.0, 0.0)


def light(xy: np.ndarray, source: np.ndarray, i0: float = 100.0, d0: float = 1.0) -> float:
    """The sim's light field: I = I0 / (1 + (d / d0)^2)."""
    return i0 / (1.0 + (np.linalg.norm(xy - source) / d0) ** 2)


def test_robots_as_particles_climb_to_the_light_source():
    rng = np.random.default_rng(3)
    source = np.array([14.0, 6.0])
    n, comm_range, dt = 10, 8.0, 1.0
    xs = rng.uniform(0.0, 20.0, size=(n, 2))
    swarm = [Particle(2, PSOParams(v_max=0.2), np.random.default_rng(k)) for k in range(n)]
    for _ in range(500):
        reports = [p.best for p in swarm]  # last broadcast RobotState: each robot's p_best
        new = []
        for k, p in enumerate(swarm):
            reading = light(xs[k], source) + rng.normal(0.0, 0.05)
            near = [r for j, r in enumerate(reports) if j != k and r is not None
                    and np.linalg.norm(xs[j] - xs[k]) <= comm_range]
            n_best = max(near, key=lambda r: r[1]) if near else None
            new.append(xs[k] + p.update(xs[k], reading, n_best) * dt)
        xs = np.clip(np.array(new), 0.0, 20.0)
    d = np.linalg.norm(xs - source, axis=1)
    print("distances to the source:", np.round(np.sort(d), 2))
    assert np.median(d) < 0.5
    assert np.min(d) < 0.2


def test_batch_pso_matches_pyswarms_at_equal_budget(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # pyswarms logs to report.log in the working directory, from its import on
    pyswarms = pytest.importorskip("pyswarms")
    logging.getLogger("pyswarms").setLevel(logging.ERROR)
    dim, n, iters, seeds = 30, 30, 300, range(5)
    params = dict(c1=1.49618, c2=1.49618, w=0.7298)
    for name, (f, b) in BENCHMARKS.items():
        vmax = b  # half the box width, per component, for both
        ours, ref = [], []
        for seed in seeds:
            ours.append(pso_minimize(f, dim, (-b, b), n, iters, PSOParams(v_max=vmax, **params), seed).best_f)
            np.random.seed(seed)
            opt = pyswarms.single.GlobalBestPSO(
                n, dim, options=params, bounds=(np.full(dim, -b), np.full(dim, b)),
                velocity_clamp=(-vmax, vmax), bh_strategy="nearest")
            ref.append(opt.optimize(f, iters, verbose=False)[0])
        mo, mr = float(np.median(ours)), float(np.median(ref))
        print(f"{name}: core median {mo:.4g}, pyswarms median {mr:.4g}")
        assert mo <= 2.0 * mr + 1e-6, name


def test_ring_topology_and_budget():
    f, b = BENCHMARKS["sphere"]
    res = pso_minimize(f, 5, (-b, b), 12, 50, PSOParams(v_max=b), seed=1, topology="ring")
    assert res.evaluations == 600 and len(res.history) == 50
    assert all(a >= c for a, c in zip(res.history, res.history[1:]))  # global best never worsens
    assert res.best_f < 0.1 and res.best_f == pytest.approx(float(f(res.best_x[None, :])[0]))
    with pytest.raises(ValueError, match="topology"):
        pso_minimize(f, 5, (-b, b), topology="star")
