"""The own-light-slope estimate, the guided layer's separation and slope terms, and config/robot.yaml."""
import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from collabots_ros.behaviour.gradient import LightSlope as LightGradient
from collabots_ros.behaviour.layers.guided import GuidedSearchLayer
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.layers.steering import Wish
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Neighbour, Perception

P = BehaviourParams()
ROOT = Path(__file__).resolve().parents[2]


def plane(x, y):
    return 0.5 + 0.2 * x - 0.1 * y


def test_gradient_of_a_plane_from_a_square_path():
    g = LightGradient(window=100.0, ridge=1e-6)
    pts = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.5), (0.2, 0.7), (0.9, 0.1)]
    for k, (x, y) in enumerate(pts):
        g.add(float(k), x, y, plane(x, y))
    np.testing.assert_allclose(g.estimate(), [0.2, -0.1], atol=1e-4)


def test_ridge_shrinks_by_hand_and_a_straight_run_tells_only_its_own_direction():
    g = LightGradient(window=100.0, ridge=0.01)
    xs = np.linspace(0.0, 0.5, 6)  # along x only: the y slope is unknown, so it stays 0
    for k, x in enumerate(xs):
        g.add(float(k), float(x), 2.0, plane(x, 2.0))
    sxx = float(np.sum((xs - xs.mean()) ** 2))  # 0.175
    est = g.estimate()
    assert est[0] == pytest.approx(0.2 * sxx / (sxx + 0.01 * 6))  # g = Sxy / (Sxx + lambda n)
    assert est[1] == pytest.approx(0.0, abs=1e-12)


def test_gradient_window_repeats_and_too_few_samples():
    g = LightGradient(window=1.0)
    for k in range(5):
        g.add(0.1 * k, 0.1 * k, 0.0, 0.3 + 0.01 * k)
    assert g.estimate() is None  # min_samples = 6
    g.add(0.5, 0.6, 0.0, g.last_light)  # same reading as last tick (light is slower than control): dropped
    assert len(g.samples) == 5
    g.add(2.0, 1.0, 0.0, 0.5)  # older than window seconds: the first five drop out
    assert len(g.samples) == 1
    with pytest.raises(ValueError, match="window"):
        LightGradient(window=0.0)


def percept(x, y, yaw, t, light, neighbours=None):
    return Perception(t=t, x=x, y=y, yaw=yaw, light=light, neighbours=neighbours or {})


def test_separation_by_hand():
    g = GuidedSearchLayer(P, np.random.default_rng(0))
    m = Memory(0, neighbours=[Neighbour(1, 0.2, 0.0), Neighbour(2, 0.0, 5.0)])
    v = g.separation(percept(0.0, 0.0, 0.0, 0.0, 0.3), m)
    # only the close one: k (1 - d/separation) away from it
    np.testing.assert_allclose(v, [-P.k_separation * (1 - 0.2 / P.separation), 0.0])


def closest_approach(prm, seed, steps=400, noise=0.01):
    """A lone robot (its own best is the swarm best) on the guided layer, lamp at (2, 0) as in the
    scenarios (I = 1/(1 + d^2 + 0.3^2)); lower layers stand in as a straight 0.15 m/s run when silent."""
    rng = np.random.default_rng(seed)
    g, m = GuidedSearchLayer(prm, rng), Memory(0)
    x, y, yaw, dmin, dt = 0.0, 0.0, math.pi / 2, math.inf, 0.1
    for k in range(steps):
        light = 1.0 / (1.0 + (x - 2.0) ** 2 + y ** 2 + 0.09) + rng.normal(0.0, noise)
        w = g.propose(percept(x, y, yaw, k * dt, light), m) or Wish(0.15, 0.0)
        yaw += w.omega * dt
        x += w.v * math.cos(yaw) * dt
        y += w.v * math.sin(yaw) * dt
        dmin = min(dmin, math.hypot(x - 2.0, y))
    return dmin


def test_the_leader_climbs_its_own_slope_where_pso_alone_stalls():
    with_slope = [closest_approach(P, s) for s in range(10)]
    assert sum(d < 0.3 for d in with_slope) >= 7  # measured 8/10 within 0.15 m
    pso_only = [closest_approach(replace(P, grad_speed=1e-9), s) for s in range(10)]
    assert min(pso_only) > 0.5  # the stall the slope term fixes (measured: all >= 1.1 m)


def test_robot_yaml_has_every_behaviour_parameter_with_the_dataclass_default():
    doc = yaml.safe_load((ROOT / "config" / "robot.yaml").read_text())["/**"]["ros__parameters"]
    for f in fields(BehaviourParams):
        assert f.name in doc, f"config/robot.yaml lacks {f.name}"
        want = -1.0 if f.default is None else f.default  # perimeter_radius: -1 means None
        assert doc[f.name] == pytest.approx(want), f.name


def test_offset_chord_estimate_by_hand():
    from collabots_ros.behaviour.layers.perimeter import offset_chord_estimate
    # disc at (1, 2), r = 0.5; first chord along x with midpoint M = (1, 2.3); the normal leg started
    # e = 0.04 m past M, so it crossed at x = 1.04: A, B = (1.04, 2 -+ sqrt(0.25 - 0.04^2))
    h = math.sqrt(0.25 - 0.04**2)
    cx, cy, r = offset_chord_estimate((1.04, 2 - h), (1.04, 2 + h), (1.0, 2.3), (1.0, 0.0))
    assert (cx, cy, r) == pytest.approx((1.0, 2.0, 0.5))
