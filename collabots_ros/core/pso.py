"""Particle swarm optimisation: one robot = one particle; fitness = its light sensor reading.

Velocity rule (constriction-equivalent defaults of Clerc & Kennedy):
    v <- w v + c1 r1 (p_best - x) + c2 r2 (n_best - x),   r1, r2 ~ U(0, 1) per dimension
n_best is the best any neighbour in range reported (RobotState), or the particle's own best.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass
class PSOParams:
    w: float = 0.7298
    c1: float = 1.49618
    c2: float = 1.49618
    v_max: float = 0.2  # m/s for a robot: the speed the particle's velocity is clamped to

    def __post_init__(self) -> None:
        for name in ("w", "c1", "c2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"PSOParams.{name} must be finite and >= 0, got {value}")
        if not self.v_max >= 0.0:  # inf allowed: no clamp (benchmark functions)
            raise ValueError(f"PSOParams.v_max must be >= 0, got {self.v_max}")


def _clamp_norm(v: np.ndarray, v_max: float) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v * (v_max / norm) if norm > v_max else v


class Particle:
    """One robot's PSO state: personal best and velocity; the world position comes from odometry."""

    def __init__(
        self,
        dim: int = 2,
        params: PSOParams = PSOParams(),
        rng: np.random.Generator | None = None,
        maximize: bool = True,
    ) -> None:
        if not (isinstance(dim, int) and dim >= 1):
            raise ValueError(f"dim must be an int >= 1, got {dim!r}")
        self.dim = dim
        self.params = PSOParams(params.w, params.c1, params.c2, params.v_max)  # own copy: default is shared
        self.rng = rng if rng is not None else np.random.default_rng()
        self.maximize = maximize
        # a random initial heading so a lone particle still moves before anyone reports a best
        direction = self.rng.normal(size=dim)
        direction /= max(float(np.linalg.norm(direction)), 1e-12)
        self.velocity: np.ndarray = direction * self.params.v_max * self.rng.uniform(0.5, 1.0)
        self._best: tuple[np.ndarray, float] | None = None

    @property
    def best(self) -> tuple[np.ndarray, float] | None:
        if self._best is None:
            return None
        return self._best[0].copy(), self._best[1]

    def better(self, a: float, b: float) -> bool:
        """True if fitness a beats fitness b in this particle's sense (max or min)."""
        return a > b if self.maximize else a < b

    def update(self, x: np.ndarray, fitness: float, n_best: tuple[np.ndarray, float] | None) -> np.ndarray:
        """Record (x, fitness) into p_best, then return the new velocity (norm clamped to v_max)."""
        x = self._vector(x, "x")
        if not math.isfinite(fitness):
            raise ValueError(f"fitness must be finite, got {fitness}")
        if self._best is None or self.better(fitness, self._best[1]):
            self._best = (x.copy(), float(fitness))
        social = self._best
        if n_best is not None:
            nx, nf = self._vector(n_best[0], "n_best position"), float(n_best[1])
            if not math.isfinite(nf):
                raise ValueError(f"n_best fitness must be finite, got {nf}")
            if self.better(nf, social[1]):
                social = (nx, nf)
        p = self.params
        r1, r2 = self.rng.random(self.dim), self.rng.random(self.dim)
        v = p.w * self.velocity + p.c1 * r1 * (self._best[0] - x) + p.c2 * r2 * (social[0] - x)
        self.velocity = _clamp_norm(v, p.v_max)
        return self.velocity.copy()

    def _vector(self, value: np.ndarray, name: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (self.dim,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite vector of length {self.dim}, got {value!r}")
        return arr


def velocity_to_unicycle(
    v_world: np.ndarray, yaw: float, v_max: float, omega_max: float, k_heading: float = 2.0
) -> tuple[float, float]:
    """World-frame velocity wish -> (forward speed, turn rate) for a differential-drive robot.

    omega = clip(k_heading * e, +-omega_max) with e the heading error wrapped to (-pi, pi];
    v = min(|v_world|, v_max) * max(cos e, 0): drive forward only while roughly facing the wish.
    """
    vw = np.asarray(v_world, dtype=float).reshape(-1)
    if vw.shape != (2,) or not np.all(np.isfinite(vw)) or not math.isfinite(yaw):
        raise ValueError(f"v_world must be a finite 2-vector and yaw finite, got {v_world!r}, {yaw}")
    if not (v_max >= 0.0 and omega_max >= 0.0 and k_heading >= 0.0):
        raise ValueError(f"v_max, omega_max, k_heading must be >= 0, got {v_max}, {omega_max}, {k_heading}")
    speed = float(math.hypot(vw[0], vw[1]))
    if speed < 1e-12:
        return 0.0, 0.0
    e = math.atan2(vw[1], vw[0]) - yaw
    e = math.atan2(math.sin(e), math.cos(e))
    v = min(speed, v_max) * max(math.cos(e), 0.0)
    omega = max(-omega_max, min(omega_max, k_heading * e))
    return v, omega


@dataclass
class PSOResult:
    best_x: np.ndarray
    best_f: float
    history: list[float] = field(default_factory=list)  # global best after each iteration
    evaluations: int = 0


def pso_minimize(
    f: Callable[[np.ndarray], np.ndarray],
    dim: int,
    bounds: tuple[float | np.ndarray, float | np.ndarray],
    n_particles: int = 30,
    iterations: int = 100,
    params: PSOParams | None = None,
    seed: int | None = None,
    topology: str = "global",
) -> PSOResult:
    """Batch PSO for benchmark functions; f maps an (n, dim) array to n costs.

    Budget: exactly n_particles * iterations evaluations (one per particle per iteration, as pyswarms).
    v_max is per component (classic PSO); positions leaving the box are put back on it ("nearest").
    topology 'ring': each particle's n_best is the best p_best of itself and its two index neighbours.
    """
    if topology not in ("global", "ring"):
        raise ValueError(f"topology must be 'global' or 'ring', got {topology!r}")
    if n_particles < 1 or iterations < 1 or dim < 1:
        raise ValueError(f"need n_particles, iterations, dim >= 1, got {n_particles}, {iterations}, {dim}")
    p = params if params is not None else PSOParams(v_max=math.inf)
    lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (dim,))
    hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (dim,))
    if not np.all(hi > lo):
        raise ValueError("bounds must satisfy low < high in every dimension")
    rng = np.random.default_rng(seed)
    x = rng.uniform(lo, hi, size=(n_particles, dim))
    v = rng.uniform(-(hi - lo), hi - lo, size=(n_particles, dim)) * 0.1
    pbest_x = x.copy()
    pbest_f = np.full(n_particles, np.inf)
    history: list[float] = []
    ring = (np.arange(n_particles)[:, None] + np.array([-1, 0, 1])[None, :]) % n_particles
    for _ in range(iterations):
        fx = np.asarray(f(x), dtype=float).reshape(n_particles)
        improved = fx < pbest_f
        pbest_x[improved] = x[improved]
        pbest_f[improved] = fx[improved]
        if topology == "global":
            nbest_x = np.broadcast_to(pbest_x[np.argmin(pbest_f)], x.shape)
        else:
            idx = ring[np.arange(n_particles), np.argmin(pbest_f[ring], axis=1)]
            nbest_x = pbest_x[idx]
        history.append(float(pbest_f.min()))
        r1 = rng.random(x.shape)
        r2 = rng.random(x.shape)
        v = p.w * v + p.c1 * r1 * (pbest_x - x) + p.c2 * r2 * (nbest_x - x)
        v = np.clip(v, -p.v_max, p.v_max)
        x = np.clip(x + v, lo, hi)
    k = int(np.argmin(pbest_f))
    return PSOResult(pbest_x[k].copy(), float(pbest_f[k]), history, n_particles * iterations)


# ---- standard benchmark functions (vectorised over rows; minimum 0 at the origin) -------------
def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)


def griewank(x: np.ndarray) -> np.ndarray:
    i = np.sqrt(np.arange(1, x.shape[1] + 1))
    return 1.0 + np.sum(x**2, axis=1) / 4000.0 - np.prod(np.cos(x / i), axis=1)


def ackley(x: np.ndarray) -> np.ndarray:
    d = x.shape[1]
    a = -20.0 * np.exp(-0.2 * np.sqrt(np.sum(x**2, axis=1) / d))
    return a - np.exp(np.sum(np.cos(2.0 * np.pi * x), axis=1) / d) + 20.0 + math.e


BENCHMARKS: dict[str, tuple[Callable[[np.ndarray], np.ndarray], float]] = {
    "sphere": (sphere, 5.12),  # (function, half-width of the search box)
    "rastrigin": (rastrigin, 5.12),
    "griewank": (griewank, 600.0),
    "ackley": (ackley, 32.768),
}
