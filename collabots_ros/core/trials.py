"""The ACO trial used by the tests and the benchmark: converge on a generated map, block a link of the
shortest path, re-converge. Pure Python; one definition so both measure the same thing."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from collabots_ros.core.aco import ACOParams, AntColony, IterationStats, greedy_trail
from collabots_ros.core.pheromone import PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap

STAGNANT = 1.25  # lambda-branching at or below this: ants (almost) only follow the trail


def obstacle_map(seed: int) -> TopologicalMap:
    """10 x 10 lattice, three random rectangular obstacles and one rough (x3) disc, per seed."""
    rng = np.random.default_rng(seed)
    rects = []
    for _ in range(3):
        x0, y0 = rng.uniform(1, 7, 2)
        w, h = rng.uniform(1, 3, 2)
        rects.append((x0, y0, x0 + w, y0 + h))
    rough = tuple(rng.uniform(2, 6, 2))
    blocked = lambda x, y: any(a <= x <= c and b <= y <= d for a, b, c, d in rects)  # noqa: E731
    cost = lambda x1, y1, x2, y2: 3.0 if math.dist(((x1 + x2) / 2, (y1 + y2) / 2), rough) < 1.5 else 1.0  # noqa: E731
    return TopologicalMap.grid(0, 0, 9, 9, 1.0, blocked=blocked, cost=cost)


@dataclass
class RerouteTrial:
    best: float                  # shortest path length before the block
    best_after_block: float      # ... and after
    stats: list[IterationStats]  # per iteration, before the block
    stats_after_block: list[IterationStats]

    @property
    def ratio(self) -> float:
        return self.stats[-1].trail_length / self.best

    @property
    def ratio_after_block(self) -> float:
        return self.stats_after_block[-1].trail_length / self.best_after_block

    def stagnation(self, iterations: int) -> int:
        return next((x.iteration for x in self.stats if x.branching <= STAGNANT), iterations)


def reroute_trial(seed: int, pheromone: PheromoneParams, aco: ACOParams | None = None,
                  iterations: int = 50, n_ants: int = 10) -> RerouteTrial:
    """Converge, block the trail's link that lies on the shortest path (middle first, keeping the target
    reachable), re-converge."""
    m = obstacle_map(seed)
    s, t = m.nearest_place(0, 0), m.nearest_place(9, 9)
    sp, best = m.shortest_path(s, t)
    table = PheromoneTable(pheromone)
    colony = AntColony(m, table, aco or ACOParams(), np.random.default_rng(seed))
    stats = colony.run(s, t, n_ants, iterations)
    trail, _ = greedy_trail(table, m, s, t)
    trail_edges = {frozenset(e) for e in zip(trail, trail[1:])}
    shared = [e for e in zip(sp, sp[1:]) if frozenset(e) in trail_edges] or list(zip(sp, sp[1:]))
    shared.sort(key=lambda e: abs(sp.index(e[0]) - len(sp) // 2))
    best2 = best
    for e in shared:
        m.block_link(*e)
        _, best2 = m.shortest_path(s, t)
        if math.isfinite(best2):
            break
        m.unblock_link(*e)
    colony.notify_change()
    stats2 = colony.run(s, t, n_ants, iterations)
    return RerouteTrial(best, best2, stats, stats2)
