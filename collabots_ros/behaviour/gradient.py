"""A robot's own estimate of the light gradient, from its recent (odometry position, light) samples.

PSO alone stalls on bodies: the particle holding the swarm best has p_best = n_best = x, so only
its decaying momentum moves it, and the others converge onto it (a cluster short of the target).
The leader needs a direction of its own: the slope of the light under its own recent path.
Fit L(p) ~ a + g . (p - p_mean) by ridge least squares over the last `window` seconds:
    g = (X^T X + lambda I)^-1 X^T (L - L_mean),  X = positions minus their mean
lambda damps directions the robot did not move along (a straight run only tells the slope along it).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass
class LightGradient:
    """Sliding window of (t, x, y, light) samples; `estimate()` -> gradient (1/m) or None."""

    window: float = 3.0  # s of samples kept
    ridge: float = 0.01  # m^2 per sample: spreads below ~0.1 m are treated as no information
    min_samples: int = 6
    samples: deque = field(default_factory=deque)
    last_light: float = math.nan

    def __post_init__(self) -> None:
        if not self.window > 0:
            raise ValueError(f"LightGradient.window must be > 0, got {self.window}")
        if not self.ridge > 0:
            raise ValueError(f"LightGradient.ridge must be > 0, got {self.ridge}")

    def add(self, t: float, x: float, y: float, light: float) -> None:
        """Record a sample when the light reading is new (light arrives slower than control ticks)."""
        if not all(math.isfinite(v) for v in (t, x, y, light)):
            return
        if light != self.last_light:
            self.samples.append((t, x, y, light))
            self.last_light = light
        while self.samples and t - self.samples[0][0] > self.window:
            self.samples.popleft()

    def clear(self) -> None:
        self.samples.clear()
        self.last_light = math.nan

    def estimate(self) -> np.ndarray | None:
        """Ridge least-squares slope of the light over the window (None with too few samples)."""
        n = len(self.samples)
        if n < self.min_samples:
            return None
        a = np.asarray(self.samples, dtype=float)
        X = a[:, 1:3] - a[:, 1:3].mean(axis=0)
        L = a[:, 3] - a[:, 3].mean()
        # g = (X^T X + lambda I)^-1 X^T L
        return np.linalg.solve(X.T @ X + self.ridge * n * np.eye(2), X.T @ L)
