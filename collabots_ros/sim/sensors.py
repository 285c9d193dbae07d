"""Sensor models of the simulated robot, as pure numpy functions (the World feeds them poses).

Kept apart from pybullet so the formulas can be tested directly: light falloff, target-disc ground
sensor, proximity ray geometry and the noise each reading carries.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from collabots_ros.sim import SimError
from collabots_ros.sim.scenario import Target

RAY_OFFSET = 0.002  # m; proximity rays start this far outside the hull, so they never hit the own body

__all__ = [
    "RAY_OFFSET",
    "cliff_segments",
    "in_target",
    "in_targets",
    "light_intensities",
    "light_intensity",
    "noisy_ranges",
    "ray_angles",
    "ray_segments",
]


def ray_angles(n: int) -> np.ndarray:
    """n evenly spaced bearings in the robot frame, 0 = straight ahead, counter-clockwise."""
    if n < 1:
        raise SimError(f"proximity_rays: must be >= 1 (got {n})")
    return 2.0 * np.pi * np.arange(n) / n


def ray_segments(
    centers: np.ndarray, rotations: np.ndarray, angles: np.ndarray, start_radius: float, reach: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ray start/end points for k bodies: centers (k,3), rotations (k,3,3) body->world, angles (n,).

    Rays lie in the body's own x-y plane (a tilted robot's sensors tilt with it), start at the body's
    edge so they never hit the body itself, and end `reach` further out. Returns two (k*n, 3) arrays.
    """
    local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)  # (n,3)
    dirs = np.einsum("kij,nj->kni", rotations, local)  # (k,n,3) world directions
    start = centers[:, None, :] + start_radius * dirs
    end = start + reach * dirs
    return start.reshape(-1, 3), end.reshape(-1, 3)


def cliff_segments(
    centers: np.ndarray, rotations: np.ndarray, ahead: float, half_height: float, lift: float, reach: float
) -> tuple[np.ndarray, np.ndarray]:
    """Cliff (drop) sensor rays for k bodies: from `ahead` m in front of the centre, `lift` m above the
    body's bottom face, straight down the body's own -z for lift + reach. Returns two (k, 3) arrays.

    The sensor reads the first surface's distance below the bottom face (0 on flat ground, clipped at 0
    for anything standing up ahead): the drop ahead.
    """
    ex, ez = rotations[:, :, 0], rotations[:, :, 2]
    start = centers + ahead * ex - (half_height - lift) * ez
    return start, start - (lift + reach) * ez


def light_intensity(sensor_xyz: np.ndarray, targets: Sequence[Target]) -> float:
    """Strongest light seen: I = intensity / (1 + (d/d0)^2), d = 3-D distance to the lamp at its height."""
    best = 0.0
    for t in targets:
        lamp = np.array([t.center[0], t.center[1], t.light.height])
        d = float(np.linalg.norm(np.asarray(sensor_xyz, dtype=float) - lamp))
        best = max(best, t.light.intensity / (1.0 + (d / t.light.d0) ** 2))
    return best


def light_intensities(sensor_xyz: np.ndarray, targets: Sequence[Target]) -> np.ndarray:
    """light_intensity for k sensors at once: sensor_xyz (k, 3) -> (k,) (equal to it within rounding)."""
    best = np.zeros(len(sensor_xyz))
    for t in targets:
        lamp = np.array([t.center[0], t.center[1], t.light.height])
        d2 = np.sum((np.asarray(sensor_xyz, dtype=float) - lamp) ** 2, axis=1)
        best = np.maximum(best, t.light.intensity / (1.0 + d2 / t.light.d0 ** 2))
    return best


def in_target(xy: Sequence[float], targets: Sequence[Target]) -> bool:
    """Ground sensor: true when the robot's centre lies on a target disc (the 'proper area')."""
    return any(np.hypot(xy[0] - t.center[0], xy[1] - t.center[1]) <= t.radius for t in targets)


def in_targets(xy: np.ndarray, targets: Sequence[Target]) -> np.ndarray:
    """in_target for k centres at once: xy (k, 2) -> (k,) bool."""
    xy = np.asarray(xy, dtype=float)
    inside = np.zeros(len(xy), dtype=bool)
    for t in targets:
        inside |= np.hypot(xy[:, 0] - t.center[0], xy[:, 1] - t.center[1]) <= t.radius
    return inside


def noisy_ranges(ranges: np.ndarray, sigma: float, range_max: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian range noise on hits only; a ray that saw nothing reports range_max exactly."""
    out = np.asarray(ranges, dtype=float).copy()
    hit = out < range_max
    if sigma > 0 and hit.any():
        out[hit] += rng.normal(0.0, sigma, int(hit.sum()))
    return np.clip(out, 0.0, range_max)
