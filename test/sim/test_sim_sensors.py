"""Pure sensor models: light falloff, ground disc, ray geometry, range noise (no pybullet)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from collabots_ros.sim.scenario import Light, Target
from collabots_ros.sim.sensors import (
    in_target,
    in_targets,
    light_intensities,
    light_intensity,
    noisy_ranges,
    ray_angles,
    ray_segments,
)


def test_ray_angles_even_ccw_from_ahead() -> None:
    np.testing.assert_allclose(ray_angles(4), [0, math.pi / 2, math.pi, 3 * math.pi / 2])
    with pytest.raises(ValueError, match="proximity_rays"):
        ray_angles(0)


def test_light_falloff_hand_computed() -> None:
    t = Target(center=(0.0, 0.0), radius=0.5, light=Light(intensity=2.0, d0=0.5, height=0.3))
    # sensor 0.4 m away horizontally, lamp 0.3 m up: d = 0.5, I = 2 / (1 + (0.5/0.5)^2) = 1.0
    assert light_intensity(np.array([0.4, 0.0, 0.0]), [t]) == pytest.approx(1.0)
    # right under the lamp at its height: d = 0, I = intensity
    assert light_intensity(np.array([0.0, 0.0, 0.3]), [t]) == pytest.approx(2.0)
    far = light_intensity(np.array([3.0, 4.0, 0.3]), [t])  # d = 5: 2 / (1 + 100) = 0.0198
    assert far == pytest.approx(2.0 / 101.0)


def test_light_takes_strongest_target() -> None:
    dim = Target(center=(0.0, 0.0), radius=0.5, light=Light(intensity=0.1, d0=1.0, height=0.0))
    bright = Target(center=(3.0, 0.0), radius=0.5, light=Light(intensity=1.0, d0=1.0, height=0.0))
    # at x=0.5: dim gives 0.1/1.25 = 0.08; bright gives 1/(1+6.25) = 0.138
    assert light_intensity(np.array([0.5, 0.0, 0.0]), [dim, bright]) == pytest.approx(1 / 7.25)


def test_in_target_disc_boundary() -> None:
    t = Target(center=(1.0, 1.0), radius=0.5)
    assert in_target((1.0, 1.4), [t]) and in_target((1.5, 1.0), [t])
    assert not in_target((1.36, 1.36), [t])  # 0.509 m from the centre


def test_ray_segments_rotate_with_body() -> None:
    yaw = math.pi / 2
    rot = np.array([[[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]])
    start, end = ray_segments(np.array([[1.0, 2.0, 0.03]]), rot, ray_angles(4), 0.1, 0.5)
    # ray 0 points along the body's x axis, which is world +y after a 90 deg yaw
    np.testing.assert_allclose(start[0], [1.0, 2.1, 0.03], atol=1e-12)
    np.testing.assert_allclose(end[0], [1.0, 2.6, 0.03], atol=1e-12)
    np.testing.assert_allclose(end[1], [0.4, 2.0, 0.03], atol=1e-12)  # ray 1: world -x


def test_noisy_ranges_only_on_hits() -> None:
    rng = np.random.default_rng(1)
    r = np.array([0.5, 0.2, 0.5, 0.0])
    out = noisy_ranges(r, 0.01, 0.5, rng)
    assert out[0] == 0.5 and out[2] == 0.5
    assert out[1] != 0.2 and abs(out[1] - 0.2) < 0.05
    assert out[3] >= 0.0
    many = noisy_ranges(np.full(20000, 0.25), 0.01, 0.5, np.random.default_rng(2))
    assert many.std() == pytest.approx(0.01, rel=0.05)


def test_batched_light_and_ground_match_the_single_point_formulas() -> None:
    targets = [Target(center=(0.0, 0.0), radius=0.5, light=Light(intensity=0.4, d0=1.0, height=0.3)),
               Target(center=(3.0, 1.0), radius=0.2, light=Light(intensity=1.0, d0=0.5, height=0.0))]
    pts = np.random.default_rng(3).uniform(-1.0, 4.0, (50, 3))
    np.testing.assert_allclose(light_intensities(pts, targets), [light_intensity(q, targets) for q in pts], rtol=1e-12)
    xy = np.array([[0.0, 0.4], [3.1, 1.1], [3.0, 1.25], [1.5, 0.5]])
    assert in_targets(xy, targets).tolist() == [in_target(q, targets) for q in xy] == [True, True, False, False]
    assert in_targets(np.zeros((0, 2)), targets).shape == (0,) and light_intensities(np.zeros((0, 3)), targets).shape == (0,)
