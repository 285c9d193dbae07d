"""A robot's estimate of the light gradient from recent (position, light) samples: its own, and those its
neighbours report. One estimator for every layer that needs the slope of the light.

PSO alone stalls on bodies: the particle holding the swarm best has p_best = n_best = x, so only
its decaying momentum moves it, and the others converge onto it (a cluster short of the target).
The leader needs a direction of its own: the slope of the light under its own recent path (layer 2).
Self-assembly (layer 5) needs the way across a gap, and adds the neighbours' readings (RobotState.fitness)
for the baseline a lone straight run lacks.

Fit L(p) ~ a + g . (p - p_mean) by ridge least squares over the last `window` seconds:
    g = (X^T X + lambda n I)^-1 X^T (L - L_mean),  X = positions minus their mean, n samples
lambda damps directions the samples do not spread along (a straight run only tells the slope along it).
It is per sample, so the damping means the same spread (sqrt(lambda) m) whether the window holds a
dozen own samples or a hundred own and heard ones.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.behaviour.params import BehaviourError


@dataclass
class LightSlope:
    """Sliding window of (t, x, y, light) samples; `gradient(now)` (1/m) or None, `heading(now)` (rad) or nan."""

    window: float = 6.0  # s of samples kept
    ridge: float = 0.001  # m^2 per sample: spreads below sqrt(ridge) m are treated as no information
    min_samples: int = 6
    drop_repeats: bool = True  # skip a reading equal to the last one (own light arrives slower than control ticks)
    samples: deque = field(default_factory=deque)
    last_light: float = math.nan

    def __post_init__(self) -> None:
        if not self.window > 0:
            raise BehaviourError(f"LightSlope.window must be > 0, got {self.window}")
        if not self.ridge > 0:
            raise BehaviourError(f"LightSlope.ridge must be > 0, got {self.ridge}")

    def add(self, t: float, x: float, y: float, light: float) -> None:
        """Record a finite sample (with drop_repeats, only when the reading is new)."""
        if not all(math.isfinite(v) for v in (t, x, y, light)):
            return
        if not (self.drop_repeats and light == self.last_light):
            self.samples.append((t, x, y, light))
            self.last_light = light
        self._forget(t)

    def clear(self) -> None:
        self.samples.clear()
        self.last_light = math.nan

    def gradient(self, now: float) -> np.ndarray | None:
        """Ridge least-squares slope of the light over the window ending at `now` (None: too few samples)."""
        self._forget(now)
        n = len(self.samples)
        if n < self.min_samples:
            return None
        a = np.asarray(self.samples, dtype=float)
        X = a[:, 1:3] - a[:, 1:3].mean(axis=0)
        L = a[:, 3] - a[:, 3].mean()
        # g = (X^T X + lambda n I)^-1 X^T L
        return np.linalg.solve(X.T @ X + self.ridge * n * np.eye(2), X.T @ L)

    def estimate(self) -> np.ndarray | None:
        """The gradient over the window ending at the newest sample."""
        return self.gradient(self.samples[-1][0]) if self.samples else None

    def heading(self, now: float) -> float:
        """The direction of steepest ascent, nan while unknown."""
        g = self.gradient(now)
        return math.nan if g is None or float(np.hypot(*g)) < 1e-9 else math.atan2(g[1], g[0])

    def _forget(self, now: float) -> None:
        while self.samples and now - self.samples[0][0] > self.window:
            self.samples.popleft()
