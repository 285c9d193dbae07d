"""Ant colony optimisation on the topological map: pheromone-heuristic choice, trails, stagnation.

Choice rule (the paper's control 4):  P_ij = tau_ij^alpha * eta_ij^beta / sum_k tau_ik^alpha * eta_ik^beta
over the allowed next places k (unblocked links, not yet visited), with
eta_ij = extra(j) / (weight_ij + h(j)): the link's own effort plus, when the target is known, an
estimate h(j) of the effort left from j (A*-style; the topological analogue of a light reading), or,
with the progress heuristic, eta_ij = extra(j) / (weight_ij + h(j) - h(i) + unit): the effort a step
costs beyond the progress it makes (scale-free: the same at 5 or 500 cells from the target).

The colony walks all its ants at once over padded neighbour arrays (TopologicalMap.adjacency):
tau^alpha * eta^beta is one array per iteration, a step is a handful of numpy operations for every ant.
Adaptations for maps larger than a few dozen places (each switchable; docs/paper.md has the
measurements): ants backtrack at dead ends, aging by normalised hops, the progress heuristic, an
elitist (best-so-far) deposit, a step cap relative to the best trail, a length bound from the best
length (a walk that can no longer come close to the best ends), local search on the paths found.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from collabots_ros.core.ant_walk import (
    ARRIVED,
    BOUND,
    DEAD_END,
    LENGTH_CAP,
    Walk,
    branching_read_out,
    greedy_read_out,
    walk_ants,
)
from collabots_ros.core.path_search import hop_weights, shortcut_path, tube_path
from collabots_ros.core.pheromone import PheromoneTable, normalised_hops
from collabots_ros.core.topomap import TopologicalMap

EtaExtra = Mapping[int, float] | Callable[[int], float] | None
Remaining = Callable[[int], float] | None


@dataclass
class AlphaSchedule:
    """Adaptive alpha: low after start or a change (trail not yet trustworthy), rising as the trail stabilises.

    alpha = alpha_min + (alpha_max - alpha_min) * (1 - exp(-stable / rise)), where `stable` counts
    consecutive iterations with an unchanged greedy trail.
    """

    alpha_min: float = 0.5  # alpha right after the start or a change
    alpha_max: float = 2.0  # alpha approached while the trail stays the same
    rise: float = 10.0  # iterations of an unchanged trail for 63 % of the rise
    stable: int = 0  # state: consecutive iterations with an unchanged greedy trail
    _last: tuple[int, ...] | None = None  # state: the last greedy trail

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
    alpha: float = 1.0  # pheromone exponent of the choice rule
    beta: float = 4.0  # heuristic exponent of the choice rule
    adaptive_alpha: bool = False  # alpha follows `schedule` (low after a change, rising while stable)
    schedule: AlphaSchedule = field(default_factory=AlphaSchedule)  # the adaptive-alpha state
    deposit: str = "best"  # "best": the iteration's shortest arrival deposits; "all": every arrival does
    goal_heuristic: bool = True  # eta includes the straight-line distance to the known target
    max_steps: int | None = None  # an ant's moves (forward and back); default 2 x places: a full backtracking walk
    backtrack: bool = True  # at a dead end an ant steps back along its path (places stay tabu); off: it dies
    progress_heuristic: bool = True  # eta = 1 / (w + h(j) - h(i) + unit) instead of 1 / (w + h(j))
    aging_hops: str = "normalised"  # "normalised": h = L / straight-line distance; "length": L in hops
    elitist: bool = True  # the best path found so far deposits too, every iteration (max-min style)
    step_cap: float = 3.0  # once a trail is known an ant gives up after step_cap x its hops (0: never)
    shortcut: bool = True  # local search on every arrival: jump to a later place of its path over one link
    tube: int = 1  # local search on the iteration's best: shortest path within this many links of it (0: off)
    bound: float = 1.5  # an ant ends once its path weight + h(current) reaches bound x the best length (0: never)

    def __post_init__(self) -> None:
        if not (self.alpha >= 0.0 and math.isfinite(self.alpha)):
            raise ValueError(f"alpha must be finite and >= 0, got {self.alpha}")
        if not (self.beta >= 0.0 and math.isfinite(self.beta)):
            raise ValueError(f"beta must be finite and >= 0, got {self.beta}")
        if self.deposit not in ("all", "best"):
            raise ValueError(f"deposit must be 'all' or 'best', got {self.deposit!r}")
        if self.aging_hops not in ("normalised", "length"):
            raise ValueError(f"aging_hops must be 'normalised' or 'length', got {self.aging_hops!r}")
        if self.max_steps is not None and not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise ValueError(f"max_steps must be None or an int >= 1, got {self.max_steps!r}")
        if not (isinstance(self.tube, int) and self.tube >= 0):
            raise ValueError(f"tube must be an int >= 0 (0: off), got {self.tube!r}")
        if not (self.step_cap == 0.0 or (self.step_cap >= 1.0 and math.isfinite(self.step_cap))):
            raise ValueError(f"step_cap must be 0 (off) or finite and >= 1, got {self.step_cap}")
        if not (self.bound == 0.0 or (self.bound >= 1.0 and math.isfinite(self.bound))):
            raise ValueError(f"bound must be 0 (off) or finite and >= 1, got {self.bound}")

    @classmethod
    def literal(cls, **overrides) -> ACOParams:
        """The paper read literally: ants die at dead ends, aging by path length, eta = 1/(w + h(j)),
        only the iteration's best deposits, no step cap, no length bound, no local search."""
        base = {"backtrack": False, "progress_heuristic": False, "aging_hops": "length", "elitist": False,
                "step_cap": 0.0, "shortcut": False, "tube": 0, "bound": 0.0}
        base.update(overrides)
        return cls(**base)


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
    unit: float | None = None,
) -> tuple[list[int], np.ndarray]:
    """Allowed next places and P_ij = tau^alpha * eta^beta / sum (computed in log space, never NaN).

    With `unit` given (and h), eta is the progress form extra / (weight + h(j) - h(current) + unit)."""
    candidates = [j for j in topomap.neighbours(current) if j not in visited]
    if not candidates:
        return [], np.zeros(0)
    tau = np.array([table.tau(current, j) for j in candidates])
    weight = np.array([topomap.weight(current, j) for j in candidates])
    extra = np.array([_extra(eta_extra, j) for j in candidates])
    rest = np.zeros(len(candidates))
    if h is not None:
        rest = np.array([h(j) for j in candidates], dtype=float)
        bad = ~((rest >= 0.0) & np.isfinite(rest))
        if bad.any():
            j = candidates[int(np.argmax(bad))]
            raise ValueError(f"h (remaining effort) for place {j} must be finite and >= 0, got {rest[bad][0]}")
    effort = weight + rest
    if unit is not None and h is not None:
        effort = np.maximum(effort - float(h(current)), 0.0) + unit  # >= unit: the step's excess effort
    with np.errstate(divide="ignore"):
        lt = alpha * np.log(tau) if alpha > 0.0 else np.zeros(len(candidates))
    logs = lt + beta * np.log(extra / effort)
    top = logs.max()
    if top == -math.inf:  # every candidate at tau = 0: fall back to uniform
        return candidates, np.full(len(candidates), 1.0 / len(candidates))
    w = np.exp(logs - top)
    return candidates, w / w.sum()


def choose_next(table: PheromoneTable, topomap: TopologicalMap, current: int, visited: set[int] | frozenset[int],
                alpha: float, beta: float, rng: np.random.Generator, eta_extra: EtaExtra = None,
                h: Remaining = None, unit: float | None = None) -> int | None:
    """Sample the next place by the pheromone-heuristic rule (choice_probabilities); None at a dead end."""
    candidates, p = choice_probabilities(table, topomap, current, visited, alpha, beta, eta_extra, h, unit)
    if not candidates:
        return None
    k = int(np.searchsorted(np.cumsum(p), rng.random(), side="right"))
    return candidates[min(k, len(candidates) - 1)]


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
    unit: float | None = None,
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
        candidates, p = choice_probabilities(table, topomap, i, visited, alpha, beta, None, h, unit)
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
    arrived: int = 0  # ants that reached the target
    dead_ends: int = 0  # ants that died in a dead end (backtrack off) or backtracked to the source with nothing left
    length_capped: int = 0  # ants stopped by the move budget (max_steps, or step_cap x the best trail's hops)
    bounded: int = 0  # ants ended by the length bound (path weight + h >= bound x the best length)
    backtracks: int = 0  # backward moves of all ants (each one a dead end survived)
    max_tau: float = 0.0  # strongest pheromone on the map after this iteration's deposits


@dataclass
class ColonyRun:
    """What run() returns: per-iteration stats and the colony's answer (iterates like the stats list)."""

    stats: list[IterationStats]
    trail: list[int]  # greedy max-tau trail at the end ([] if it gets lost): what a robot would follow
    trail_length: float
    best_path: list[int]  # shortest ant path found so far
    best_length: float

    def __iter__(self):
        return iter(self.stats)

    def __len__(self) -> int:
        return len(self.stats)

    def __getitem__(self, k):
        return self.stats[k]




class AntColony:
    """Ants travel source -> target, choose by the rule above, deposit on success (aged, see ACOParams)."""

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
        self._eta_key: tuple | None = None
        self._eta_pow: np.ndarray | None = None
        self._h_key: tuple | None = None
        self._h: np.ndarray | None = None
        self._tube_seen: dict[tuple[int, ...], list[int]] = {}
        self._tube_adj = None

    @property
    def alpha(self) -> float:
        return self.params.schedule.alpha if self.params.adaptive_alpha else self.params.alpha

    def notify_change(self) -> None:
        """Tell the colony the world changed (blocked link, lost robot): trust pheromone less."""
        self.params.schedule.notify_change()
        self.best_length = self.topomap.path_length(self.best_path) if self.best_path else math.inf
        if math.isinf(self.best_length):
            self.best_path = []
        self._eta_key = None

    def remaining(self, target: int) -> Remaining:
        """h(j): straight-line distance to the target, a lower bound on effort since cost multipliers >= 1."""
        if not self.params.goal_heuristic:
            return None
        goal = self.topomap.position(target)
        xy = self.topomap.position
        return lambda j: math.dist(xy(j), goal)

    @property
    def unit(self) -> float | None:
        """The progress heuristic's offset (the shortest link), None when it is off."""
        p = self.params
        return self.hop_unit if (p.progress_heuristic and p.goal_heuristic) else None

    def remaining_array(self, target: int) -> np.ndarray:
        """h of every place as an array (zeros when the goal heuristic is off), cached per target."""
        key = (target, self.topomap.n_places, self.params.goal_heuristic)
        if self._h_key != key:
            n = self.topomap.n_places
            if self.params.goal_heuristic:
                xy = np.asarray([self.topomap.position(i) for i in range(n)], dtype=float)
                self._h = np.hypot(*(xy - np.asarray(self.topomap.position(target))).T)
            else:
                self._h = np.zeros(n)
            self._h_key = key
        return self._h

    # ---- vectorised choice ----------------------------------------------------------------------
    def eta_power(self, target: int, beta: float) -> np.ndarray:
        """eta_ij^beta for every (place, neighbour slot), each row scaled to max 1 (P is per row)."""
        adj = self.topomap.adjacency()
        key = (target, beta, id(adj), self.params.goal_heuristic, self.params.progress_heuristic)
        if self._eta_key == key:
            return self._eta_pow
        w = adj.weight
        valid = adj.nbr >= 0
        if self.params.goal_heuristic:
            h = self.remaining_array(target)
            effort = w + np.where(valid, h[np.maximum(adj.nbr, 0)], 0.0)
            if self.unit is not None:
                effort = np.maximum(effort - h[:, None], 0.0) + self.unit
        else:
            effort = w
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(valid, 1.0 / effort, 0.0)
            top = eta.max(axis=1, keepdims=True)
            eta = np.where(top > 0, eta / np.where(top > 0, top, 1.0), 0.0)
        self._eta_pow = eta ** beta if beta != 1.0 else eta
        self._eta_pow[~valid] = 0.0
        self._eta_key = key
        return self._eta_pow

    def edge_tau(self) -> np.ndarray:
        """tau of every link, indexed like TopologicalMap.adjacency().edges."""
        adj = self.topomap.adjacency()
        return self.table.tau_array(adj.index, len(adj.edges))

    def choice_weights(self, target: int, alpha: float, beta: float, tau: np.ndarray | None = None) -> np.ndarray:
        """tau^alpha * eta^beta for every (place, neighbour slot): one array per iteration."""
        adj = self.topomap.adjacency()
        tau = (self.edge_tau() if tau is None else tau)[np.maximum(adj.edge, 0)]
        if alpha != 1.0:
            tau = tau ** alpha
        return tau * self.eta_power(target, beta)

    def _walk(self, source: int, target: int, weights: np.ndarray, n_ants: int, max_moves: int,
              limit: float = math.inf) -> Walk:
        """All ants at once (ant_walk.walk_ants) with this colony's map, h, random numbers and backtracking."""
        return walk_ants(self.topomap.adjacency(), source, target, weights, n_ants, max_moves,
                         self.remaining_array(target), self.rng, self.params.backtrack, limit)

    def _greedy(self, source: int, target: int, tau: np.ndarray) -> tuple[list[int], float]:
        """greedy_trail on the arrays (ant_walk.greedy_read_out)."""
        return greedy_read_out(self.topomap.adjacency(), source, target, tau)

    def _branching(self, trail: list[int], weights: np.ndarray, lam: float = 0.05) -> float:
        """branching_factor on the arrays, by the rule the ants use (ant_walk.branching_read_out)."""
        return branching_read_out(self.topomap.adjacency(), self.topomap.n_places, trail, weights, lam)

    def _tube(self, path: list[int]) -> list[int]:
        """tube_path with the colony's radius, remembered per path (the same ant path recurs once the
        colony converges)."""
        adj = self.topomap.adjacency()
        if self._tube_adj is not adj:  # a link changed: earlier answers may cross it
            self._tube_seen, self._tube_adj = {}, adj
        key = tuple(path)
        out = self._tube_seen.get(key)
        if out is None:
            if len(self._tube_seen) >= 256:
                self._tube_seen.clear()
            out = self._tube_seen[key] = tube_path(self.topomap, path, self.params.tube)
        return list(out)

    def _hops(self, length: float, source: int, target: int) -> float:
        if self.params.aging_hops == "length":
            return length / self.hop_unit
        return normalised_hops(length, math.dist(self.topomap.position(source), self.topomap.position(target)))

    def _max_moves(self) -> int:
        cap = self.params.max_steps or 2 * self.topomap.n_places  # each place entered and left at most once
        if self.params.step_cap and self.best_path:
            cap = min(cap, max(1, math.ceil(self.params.step_cap * (len(self.best_path) - 1))))
        return cap

    def _limit(self) -> float:
        """Where the length bound ends a walk: bound x the best length (a sampled path that long, even
        straightened by the local search, rarely beats the best; inf while none is known or bound is 0)."""
        if not (self.params.bound and self.best_path):
            return math.inf
        return self.params.bound * self.best_length

    def run(self, source: int, target: int, n_ants: int, iterations: int) -> ColonyRun:
        if n_ants < 1 or iterations < 0:
            raise ValueError(f"need n_ants >= 1 and iterations >= 0, got {n_ants}, {iterations}")
        self.topomap._check_place(source)
        self.topomap._check_place(target)
        stats: list[IterationStats] = []
        beta = self.params.beta
        trail, trail_len = greedy_trail(self.table, self.topomap, source, target)
        weights, w_alpha = None, None
        for _ in range(iterations):
            alpha = self.alpha
            if weights is None or alpha != w_alpha:
                weights, w_alpha = self.choice_weights(target, alpha, beta), alpha
            walk = self._walk(source, target, weights, n_ants, self._max_moves(), self._limit())
            found = [(walk.length(a), walk.path(a)) for a in np.flatnonzero(walk.status == ARRIVED)]
            arrived = len(found)
            self.table.evaporate()
            if self.params.shortcut:
                adj = self.topomap.adjacency()
                found = [(float(hop_weights(adj, np.asarray(q)).sum()), q)
                         for q in (shortcut_path(self.topomap, p) for _, p in found)]
            if self.params.deposit == "best" and found:
                found_dep = [min(found, key=lambda t: t[0])]
            else:
                found_dep = list(found)
            if self.params.tube and found_dep:
                length, path = min(found_dep, key=lambda t: t[0])
                if path != self.best_path:
                    better = self._tube(path)
                    found.append((self.topomap.path_length(better), better))
                    if self.params.deposit == "best":
                        found_dep = [found[-1]]
            it_best = min((t[0] for t in found), default=math.inf)
            if it_best < self.best_length:
                self.best_length, self.best_path = min(found, key=lambda t: t[0])
            if self.params.elitist and self.best_path and all(p != self.best_path for _, p in found_dep):
                found_dep.append((self.best_length, self.best_path))
            for length, path in found_dep:
                if len(path) >= 2:
                    self.table.deposit(path, hops=self._hops(length, source, target))
            tau = self.edge_tau()
            weights, w_alpha = self.choice_weights(target, alpha, beta, tau), alpha
            trail, trail_len = self._greedy(source, target, tau)
            if self.params.adaptive_alpha:
                self.params.schedule.observe(trail)
            stats.append(
                IterationStats(
                    self.iteration,
                    alpha,
                    it_best,
                    self.best_length,
                    trail_len,
                    self._branching(trail, weights),
                    arrived / n_ants,
                    arrived=arrived,
                    dead_ends=int(np.count_nonzero(walk.status == DEAD_END)),
                    length_capped=int(np.count_nonzero(walk.status == LENGTH_CAP)),
                    bounded=int(np.count_nonzero(walk.status == BOUND)),
                    backtracks=walk.backtracks,
                    max_tau=float(tau.max()) if tau.size else self.table.params.tau_min,
                )
            )
            self.iteration += 1
        return ColonyRun(stats, trail, trail_len, list(self.best_path), self.best_length)
