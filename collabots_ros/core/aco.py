"""Ant colony optimisation on the topological map: pheromone-heuristic choice, trails, stagnation.

Choice rule (the paper's control 4):  P_ij = tau_ij^alpha * eta_ij^beta / sum_k tau_ik^alpha * eta_ik^beta
over the allowed next places k (unblocked links, not yet visited), with
eta_ij = extra(j) / (weight_ij + h(j)): the link's own effort plus, when the target is known, an
estimate h(j) of the effort left from j (A*-style; the topological analogue of a light reading).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.core.pheromone import PheromoneTable
from collabots_ros.core.topomap import TopologicalMap

EtaExtra = Mapping[int, float] | Callable[[int], float] | None
Remaining = Callable[[int], float] | None


@dataclass
class AlphaSchedule:
    """Adaptive alpha: low after start or a change (trail not yet trustworthy), rising as the trail stabilises.

    alpha = alpha_min + (alpha_max - alpha_min) * (1 - exp(-stable / rise)), where `stable` counts
    consecutive iterations with an unchanged greedy trail.
    """

    alpha_min: float = 0.5
    alpha_max: float = 2.0
    rise: float = 10.0
    stable: int = 0
    _last: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if not (0.0 <= self.alpha_min <= self.alpha_max and math.isfinite(self.alpha_max)):
            raise ValueError(f"need 0 <= alpha_min <= alpha_max, got {self.alpha_min}, {self.alpha_max}")
        if not self.rise > 0.0:
            raise ValueError(f"rise must be > 0, got {self.rise}")

    @property
    def alpha(self) -> float:
        return self.alpha_min + (self.alpha_max - self.alpha_min) * (1.0 - math.exp(-self.stable / self.rise))

    def observe(self, trail: list[int]) -> float:
        key = tuple(trail)
        self.stable = self.stable + 1 if key and key == self._last else 0
        self._last = key
        return self.alpha

    def notify_change(self) -> None:
        """A blocked link or a lost robot: the pheromone no longer reflects optimality."""
        self.stable = 0
        self._last = None


@dataclass
class ACOParams:
    alpha: float = 1.0
    beta: float = 5.0
    adaptive_alpha: bool = False
    schedule: AlphaSchedule = field(default_factory=AlphaSchedule)
    deposit: str = "best"  # "best": the iteration's shortest arrival deposits; "all": every arrival does
    goal_heuristic: bool = True  # eta includes the straight-line distance to the known target
    max_steps: int | None = None  # default: number of places

    def __post_init__(self) -> None:
        if not (self.alpha >= 0.0 and math.isfinite(self.alpha)):
            raise ValueError(f"alpha must be finite and >= 0, got {self.alpha}")
        if not (self.beta >= 0.0 and math.isfinite(self.beta)):
            raise ValueError(f"beta must be finite and >= 0, got {self.beta}")
        if self.deposit not in ("all", "best"):
            raise ValueError(f"deposit must be 'all' or 'best', got {self.deposit!r}")


def _extra(eta_extra: EtaExtra, j: int) -> float:
    if eta_extra is None:
        return 1.0
    value = eta_extra(j) if callable(eta_extra) else eta_extra.get(j, 1.0)
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"eta_extra for place {j} must be finite and > 0, got {value}")
    return float(value)


def choice_probabilities(
    table: PheromoneTable,
    topomap: TopologicalMap,
    current: int,
    visited: set[int] | frozenset[int],
    alpha: float,
    beta: float,
    eta_extra: EtaExtra = None,
    h: Remaining = None,
) -> tuple[list[int], np.ndarray]:
    """Allowed next places and P_ij = tau^alpha * eta^beta / sum (computed in log space, never NaN)."""
    candidates = [j for j in topomap.neighbours(current) if j not in visited]
    if not candidates:
        return [], np.zeros(0)
    logs = []
    for j in candidates:
        tau = table.tau(current, j)
        rest = h(j) if h is not None else 0.0
        if not (rest >= 0.0 and math.isfinite(rest)):
            raise ValueError(f"h (remaining effort) for place {j} must be finite and >= 0, got {rest}")
        eta = _extra(eta_extra, j) / (topomap.weight(current, j) + rest)
        lt = alpha * math.log(tau) if tau > 0.0 else (-math.inf if alpha > 0.0 else 0.0)
        logs.append(lt + beta * math.log(eta))
    top = max(logs)
    if top == -math.inf:  # every candidate at tau = 0: fall back to uniform
        return candidates, np.full(len(candidates), 1.0 / len(candidates))
    w = np.exp(np.array(logs) - top)
    return candidates, w / w.sum()


def choose_next(
    table: PheromoneTable,
    topomap: TopologicalMap,
    current: int,
    visited: set[int] | frozenset[int],
    alpha: float,
    beta: float,
    rng: np.random.Generator,
    eta_extra: EtaExtra = None,
    h: Remaining = None,
) -> int | None:
    """Sample the next place by the pheromone-heuristic rule; None at a dead end."""
    candidates, p = choice_probabilities(table, topomap, current, visited, alpha, beta, eta_extra, h)
    if not candidates:
        return None
    u = rng.random()
    c = 0.0
    for j, pj in zip(candidates, p):
        c += pj
        if u < c:
            return j
    return candidates[-1]


def greedy_trail(
    table: PheromoneTable, topomap: TopologicalMap, source: int, target: int
) -> tuple[list[int], float]:
    """Follow the strongest pheromone (ties: shorter link) without revisits; ([], inf) if it gets lost."""
    path = [source]
    visited = {source}
    current = source
    while current != target:
        options = [j for j in topomap.neighbours(current) if j not in visited]
        if not options:
            return [], math.inf
        current = max(options, key=lambda j: (table.tau(current, j), -topomap.weight(current, j), -j))
        path.append(current)
        visited.add(current)
    return path, topomap.path_length(path)


def branching_factor(
    table: PheromoneTable,
    topomap: TopologicalMap,
    trail: list[int],
    alpha: float,
    beta: float,
    lam: float = 0.05,
    h: Remaining = None,
) -> float:
    """lambda-branching factor of the choice rule along a route (stagnation measure, Dorigo & Gambardella).

    At each place i of `trail` (target excluded, earlier places tabu) count the candidates j with
    P_ij >= lam * max_k P_ik; return the mean. 1.0 means every ant follows the trail (stagnation);
    larger values mean alternatives are still alive. nan for an empty trail.
    """
    if not 0.0 <= lam <= 1.0:
        raise ValueError(f"lam must be in [0, 1], got {lam}")
    visited: set[int] = set()
    counts = []
    for i in trail[:-1]:
        visited.add(i)
        candidates, p = choice_probabilities(table, topomap, i, visited, alpha, beta, None, h)
        if candidates:
            counts.append(int(np.count_nonzero(p >= lam * p.max())))
    return float(np.mean(counts)) if counts else math.nan


@dataclass
class IterationStats:
    iteration: int
    alpha: float
    best_length: float  # this iteration's shortest successful ant (inf if none arrived)
    best_so_far: float
    trail_length: float  # greedy max-tau trail from source to target (inf if it gets lost)
    branching: float
    success_rate: float


class AntColony:
    """Ants travel source -> target, choose by the rule above, deposit on success (aged by travel)."""

    def __init__(
        self,
        topomap: TopologicalMap,
        table: PheromoneTable,
        params: ACOParams | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.topomap = topomap
        self.table = table
        self.params = params if params is not None else ACOParams()
        self.rng = rng if rng is not None else np.random.default_rng()
        self.best_path: list[int] = []
        self.best_length = math.inf
        self.iteration = 0
        weights = [k.weight for k in topomap.links()]
        # age unit: one unobstructed hop; an ant's age is its travel effort in hops (= time at const speed)
        self.hop_unit = min(weights) if weights else 1.0

    @property
    def alpha(self) -> float:
        return self.params.schedule.alpha if self.params.adaptive_alpha else self.params.alpha

    def notify_change(self) -> None:
        """Tell the colony the world changed (blocked link, lost robot): trust pheromone less."""
        self.params.schedule.notify_change()
        self.best_length = self.topomap.path_length(self.best_path) if self.best_path else math.inf
        if math.isinf(self.best_length):
            self.best_path = []

    def remaining(self, target: int) -> Remaining:
        """h(j): straight-line distance to the target, a lower bound on effort since cost multipliers >= 1."""
        if not self.params.goal_heuristic:
            return None
        goal = self.topomap.position(target)
        xy = self.topomap.position
        return lambda j: math.dist(xy(j), goal)

    def construct(self, source: int, target: int, alpha: float, beta: float) -> list[int] | None:
        """One ant's walk; None if it hits a dead end or runs out of steps."""
        max_steps = self.params.max_steps or self.topomap.n_places
        h = self.remaining(target)
        path = [source]
        visited = {source}
        current = source
        for _ in range(max_steps):
            if current == target:
                return path
            nxt = choose_next(self.table, self.topomap, current, visited, alpha, beta, self.rng, h=h)
            if nxt is None:
                return None
            path.append(nxt)
            visited.add(nxt)
            current = nxt
        return path if current == target else None

    def run(self, source: int, target: int, n_ants: int, iterations: int) -> list[IterationStats]:
        if n_ants < 1 or iterations < 0:
            raise ValueError(f"need n_ants >= 1 and iterations >= 0, got {n_ants}, {iterations}")
        stats: list[IterationStats] = []
        beta = self.params.beta
        for _ in range(iterations):
            alpha = self.alpha
            found = []
            for _ in range(n_ants):
                path = self.construct(source, target, alpha, beta)
                if path is not None:
                    found.append((self.topomap.path_length(path), path))
            self.table.evaporate()
            if self.params.deposit == "best" and found:
                found_dep = [min(found, key=lambda t: t[0])]
            else:
                found_dep = found
            for length, path in found_dep:
                self.table.deposit(path, hops=length / self.hop_unit)
            it_best = min((t[0] for t in found), default=math.inf)
            if it_best < self.best_length:
                self.best_length, self.best_path = min(found, key=lambda t: t[0])
            trail, trail_len = greedy_trail(self.table, self.topomap, source, target)
            if self.params.adaptive_alpha:
                self.params.schedule.observe(trail)
            stats.append(
                IterationStats(
                    self.iteration,
                    alpha,
                    it_best,
                    self.best_length,
                    trail_len,
                    branching_factor(self.table, self.topomap, trail, alpha, beta, h=self.remaining(target)),
                    len(found) / n_ants,
                )
            )
            self.iteration += 1
        return stats
