"""Virtual pheromone: one table per robot, the paper's four controls, exact merging of neighbours' deposits.

Controls (each switchable for ablation, defaults from the paper's code):
  1. evaporation every iteration          tau <- tau * (1 - rho)                       rho = 0.1
  2. aging: a deposit after h hops        s = agefactor ** h                            agefactor = 0.9
  3. limiting and smoothing               tau <- tau + s * delta * (tau_max - tau)      tau_max = 100, delta = 0.33
  4. pheromone-heuristic choice           lives in aco.py (P_ij ~ tau^alpha * eta^beta)

Why the state is an integer per edge: smoothing is multiplicative in the gap g = tau_max - tau
(g <- (1 - s*delta) * g), so in log-gap space every reinforcement adds a constant that depends on s
only, never on the current level. Quantising that constant to an integer number of quanta makes
reinforcements plain integer additions: merging deposits is then exactly commutative and associative
(not just up to rounding), which hypothesis checks with ==. Evaporation (state-dependent) converts
to a float level and back. With limiting off the state is the level itself in fixed point
(tau <- tau + s * delta * tau_max, unbounded), again an integer sum.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from collabots_ros.core.topomap import Edge, edge_key

Q_LOG = 2.0 ** -40  # log-gap quantum (nats): relative error of tau_max - tau below 1e-12 per deposit
Q_ADD = 2.0 ** -30  # level quantum in additive mode (pheromone units)
K_CAP_LOG = int(60.0 / Q_LOG)  # e^-60 of the gap is left: tau == tau_max in float64


@dataclass
class PheromoneParams:
    rho: float = 0.1  # evaporation: tau <- tau * (1 - rho) per period (paper: pstrength * 0.9)
    agefactor: float = 0.9  # aging: a deposit after h hops has strength agefactor ** h (paper: 0.9)
    tau_max: float = 100.0  # limiting: the level a trail approaches and never passes (paper: tmax = 100)
    delta: float = 0.33  # smoothing: tau += s * delta * (tau_max - tau) per deposit (paper: 0.33)
    tau_min: float = 1.0  # floor: an edge never reads below it, so choice never sees tau = 0
    evaporation: bool = True  # control 1 on/off (ablation)
    aging: bool = True  # control 2 on/off (ablation): off = every deposit at full strength
    limiting: bool = True  # limiting + smoothing (off: additive deposits of s * delta * tau_max, no cap)
    evaporation_period: float = 3.0  # s per iteration of evaporate(dt): a trail lives about a minute (docs/trails.md)
    max_seen: int = 4096  # deposit ids remembered for exactly-once merging

    def __post_init__(self) -> None:
        if not (0.0 <= self.rho < 1.0):
            raise ValueError(f"rho must be in [0, 1), got {self.rho}")
        if not (0.0 < self.agefactor <= 1.0):
            raise ValueError(f"agefactor must be in (0, 1], got {self.agefactor}")
        if not (0.0 < self.tau_max and math.isfinite(self.tau_max)):
            raise ValueError(f"tau_max must be finite and > 0, got {self.tau_max}")
        if not (0.0 < self.delta < 1.0):
            raise ValueError(f"delta must be in (0, 1), got {self.delta}")
        if not (0.0 <= self.tau_min < self.tau_max):
            raise ValueError(f"tau_min must be in [0, tau_max), got {self.tau_min}")
        if not (self.evaporation_period > 0.0 and math.isfinite(self.evaporation_period)):
            raise ValueError(f"evaporation_period must be finite and > 0, got {self.evaporation_period}")
        if not (isinstance(self.max_seen, int) and self.max_seen >= 1):
            raise ValueError(f"max_seen must be an int >= 1, got {self.max_seen}")


def normalised_hops(length: float, lower_bound: float) -> float:
    """Aging exponent of a deposit on a path of `length` whose ends are `lower_bound` apart (straight
    line, or any admissible bound): h = length / lower_bound >= 1, so s = agefactor ** h is 0.9 for a
    straight path and 0.81 for a detour of twice the distance, on a 5-cell or a 500-cell route alike.
    The literal h = path length in hops makes every long route's deposit vanish (0.9 ** 55 = 0.3 %)."""
    if not (math.isfinite(length) and length > 0.0):
        raise ValueError(f"length must be finite and > 0, got {length}")
    if not (math.isfinite(lower_bound) and lower_bound >= 0.0):
        raise ValueError(f"lower_bound must be finite and >= 0, got {lower_bound}")
    return length / lower_bound if lower_bound > 0.0 else 1.0


@dataclass(frozen=True)
class Deposit:
    """What a robot lays on its own table and sends to neighbours in range (PheromoneDeposit)."""

    deposit_id: str  # f"{sender}:{seq}", unique per sender
    sender: str
    edges: list[Edge]
    amounts: list[float]  # strength s per edge (agefactor ** hops), in [0, 1]
    hops: float


class PheromoneTable:
    """Per-robot pheromone over undirected edges; tau(i, j) reads the level, never below tau_min."""

    def __init__(self, params: PheromoneParams | None = None, owner: str = "robot") -> None:
        self.params = params if params is not None else PheromoneParams()
        self.owner = str(owner)
        self._k: dict[Edge, int] = {}
        self._level: dict[Edge, float] = {}
        self._seq = 0
        self._seen: set[str] = set()
        self._seen_order: deque[str] = deque()
        self.rejected = 0
        self.duplicates = 0
        self.merged = 0
        self._floor_k = self._k_from_level(self.params.tau_min)
        self._hot: set[Edge] = set()  # edges whose state differs from the floor: all evaporation touches

    # ---- reading ------------------------------------------------------------------------------
    def tau(self, i: int, j: int) -> float:
        return max(self._level.get(edge_key(i, j), 0.0), self.params.tau_min)

    def as_dict(self) -> dict[Edge, float]:
        return {e: max(v, self.params.tau_min) for e, v in self._level.items()}

    def __len__(self) -> int:
        return len(self._level)

    # ---- writing ------------------------------------------------------------------------------
    def set_tau(self, i: int, j: int, value: float) -> None:
        """Seed a level directly (scenario priors, tests); clamped to [0, tau_max] when limiting."""
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"tau must be finite and >= 0, got {value}")
        self._store(edge_key(i, j), self._k_from_level(value))

    def deposit(self, path: Sequence[int], hops: float = 0) -> Deposit:
        """Reinforce the edges of `path` with strength agefactor ** hops; return it for broadcasting."""
        nodes = [int(p) for p in path]
        if len(nodes) < 2:
            raise ValueError(f"path must have at least 2 places, got {len(nodes)}")
        if not (math.isfinite(hops) and hops >= 0):
            raise ValueError(f"hops must be finite and >= 0, got {hops}")
        edges = []
        for a, b in zip(nodes, nodes[1:]):
            if a == b or a < 0 or b < 0:
                raise ValueError(f"path has an invalid hop ({a}, {b})")
            edges.append(edge_key(a, b))
        s = self.params.agefactor ** hops if self.params.aging else 1.0  # aging: s = agefactor^h
        self._seq += 1
        dep = Deposit(f"{self.owner}:{self._seq}", self.owner, edges, [s] * len(edges), float(hops))
        self._remember(dep.deposit_id)
        self._apply(dep)
        return dep

    def merge(self, deposit: Deposit) -> bool:
        """Apply a neighbour's deposit exactly once; False (and a counter) if duplicate or rejected."""
        if not self._valid(deposit):
            self.rejected += 1
            return False
        if deposit.deposit_id in self._seen or deposit.sender == self.owner:
            self.duplicates += 1
            return False
        self._remember(deposit.deposit_id)
        self._apply(deposit)
        self.merged += 1
        return True

    def evaporate(self, dt: float | None = None) -> None:
        """One iteration (dt None) or dt seconds on this robot's clock: tau <- tau * (1 - rho)^(dt/period)."""
        p = self.params
        if dt is None:
            n = 1.0
        else:
            if not (math.isfinite(dt) and dt >= 0.0):
                raise ValueError(f"dt must be finite and >= 0, got {dt}")
            n = dt / p.evaporation_period
        if not p.evaporation or n == 0.0 or p.rho == 0.0:
            return
        factor = (1.0 - p.rho) ** n
        hot = list(self._hot)  # an edge at the floor stays there: skipping it changes no state
        if not hot:
            return
        k = np.fromiter((self._k[e] for e in hot), dtype=np.int64, count=len(hot))
        level = np.maximum(self._levels_of(k) * factor, p.tau_min)
        if p.limiting:  # the level's log-gap in quanta, as _k_from_level (one array for every edge)
            frac = np.minimum(level, p.tau_max) / p.tau_max
            with np.errstate(divide="ignore"):
                gap = np.rint(-np.log1p(-frac) / Q_LOG)
            k = np.where(frac >= 1.0, K_CAP_LOG, np.minimum(gap, K_CAP_LOG)).astype(np.int64)
        else:
            k = np.rint(level / Q_ADD).astype(np.int64)
        self._k.update(zip(hot, k.tolist()))
        self._level.update(zip(hot, self._levels_of(k).tolist()))
        for i in np.flatnonzero(k == self._floor_k).tolist():
            self._hot.discard(hot[i])

    def _levels_of(self, k: np.ndarray) -> np.ndarray:
        """tau of states k, as _store computes it."""
        if self.params.limiting:
            return self.params.tau_max * -np.expm1(-np.minimum(k, K_CAP_LOG) * Q_LOG)
        return k * Q_ADD

    def tau_array(self, index: Mapping[Edge, int], n: int) -> np.ndarray:
        """tau of every edge of `index` (edge -> 0..n-1) as an array, floor where nothing was laid."""
        out = np.full(n, self.params.tau_min)
        hot = list(self._hot)
        if hot:
            at = np.fromiter((index.get(e, -1) for e in hot), dtype=np.int64, count=len(hot))
            lv = np.fromiter((self._level[e] for e in hot), dtype=float, count=len(hot))
            keep = at >= 0
            out[at[keep]] = np.maximum(lv[keep], self.params.tau_min)
        return out

    # ---- internals ----------------------------------------------------------------------------
    def _increment(self, s: float) -> int:
        p = self.params
        if p.limiting:
            return round(-math.log1p(-s * p.delta) / Q_LOG)  # gap *= (1 - s*delta)
        return round(s * p.delta * p.tau_max / Q_ADD)  # tau += s * delta * tau_max

    def _apply(self, dep: Deposit) -> None:
        for e, s in zip(dep.edges, dep.amounts):
            e = edge_key(*e)
            s = min(s, 1.0)  # no deposit is stronger than a fresh one: keeps tau <= tau_max
            k = self._k.get(e, 0) + self._increment(s)
            self._store(e, k)

    def _store(self, e: Edge, k: int) -> None:
        if self.params.limiting:
            k = min(k, K_CAP_LOG)  # saturating add of non-negative terms still commutes
            level = self.params.tau_max * -math.expm1(-k * Q_LOG)  # tau = tau_max * (1 - e^-kq)
        else:
            level = k * Q_ADD
        self._k[e] = k
        self._level[e] = level
        if k == self._floor_k:
            self._hot.discard(e)
        else:
            self._hot.add(e)

    def _k_from_level(self, level: float) -> int:
        p = self.params
        if p.limiting:
            frac = min(level, p.tau_max) / p.tau_max
            if frac >= 1.0:
                return K_CAP_LOG
            return min(round(-math.log1p(-frac) / Q_LOG), K_CAP_LOG)
        return round(level / Q_ADD)

    def _remember(self, deposit_id: str) -> None:
        self._seen.add(deposit_id)
        self._seen_order.append(deposit_id)
        while len(self._seen_order) > self.params.max_seen:
            self._seen.discard(self._seen_order.popleft())

    @staticmethod
    def _valid(dep: object) -> bool:
        if not isinstance(dep, Deposit) or not isinstance(dep.deposit_id, str) or not dep.deposit_id:
            return False
        if len(dep.edges) != len(dep.amounts) or not dep.edges:
            return False
        for e, s in zip(dep.edges, dep.amounts):
            if not (isinstance(e, tuple) and len(e) == 2):
                return False
            i, j = e
            if not (isinstance(i, int) and isinstance(j, int)) or isinstance(i, bool) or isinstance(j, bool):
                return False
            if i < 0 or j < 0 or i == j:
                return False
            if not (isinstance(s, (int, float)) and math.isfinite(s) and s >= 0.0):
                return False
        return True
