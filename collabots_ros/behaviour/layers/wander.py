"""Layer 1: run-and-tumble random search with Levy-distributed run lengths."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from collabots_ros.behaviour.layers.shared import Memory, obstacles
from collabots_ros.behaviour.layers.steering import Wish, steer_heading, wrap
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Layer, Perception


@dataclass
class WanderLayer:
    """Layer 1: run-and-tumble random search with Levy-distributed run lengths (always speaks)."""

    params: BehaviourParams
    rng: np.random.Generator
    layer: int = Layer.WANDER
    heading: float = math.nan
    run_left: float = 0.0  # m
    last_t: float = math.nan

    def _tumble(self, base: float, spread: float) -> None:
        p = self.params
        self.heading = wrap(base + self.rng.uniform(-spread, spread))
        # Pareto run length: l = l_min * U^(-1/mu), capped
        u = max(self.rng.random(), 1e-12)
        self.run_left = min(p.wander_min_run * u ** (-1.0 / p.levy_mu), p.wander_max_run)

    def propose(self, p: Perception, m: Memory) -> Wish | None:
        prm = self.params
        dt = 0.0 if math.isnan(self.last_t) else max(0.0, p.t - self.last_t)
        self.last_t = p.t
        if math.isnan(self.heading):
            self._tumble(p.yaw, math.pi)
        self.run_left -= math.hypot(p.vx, p.vy) * dt
        blocked = any(
            abs(a) < prm.safety_cone and c < prm.avoid_distance for a, c in obstacles(p, m, prm)
        )
        if blocked and abs(wrap(self.heading - p.yaw)) < 0.5 * math.pi:
            self._tumble(p.yaw + math.pi, 0.5 * math.pi)  # new run away from the obstacle
        elif self.run_left <= 0.0:
            self._tumble(self.heading, math.pi)
        elif dt > 0:
            self.heading = wrap(self.heading + prm.wander_sigma * math.sqrt(dt) * self.rng.standard_normal())
        return steer_heading(self.heading, prm.wander_speed, p.yaw, prm)
