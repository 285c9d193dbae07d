"""A robot's way to the target: the places it travelled (loop-erased), and one deposit on arrival.

The robot remembers the topological-map places it passed since the start; coming back to a place
erases the loop in between, so what is kept is a path, not a wander. The first time it reaches the
target it lays pheromone on the longest run of linked places ending there (aging: agefactor^h with
h = path length / straight distance, in PheromoneTable.deposit) and the robot node sends that deposit to its neighbours.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from collabots_ros.core.pheromone import Deposit, PheromoneTable, normalised_hops
from collabots_ros.core.topomap import TopologicalMap


@dataclass(frozen=True)
class TrailDeposit:
    path: list[int]  # places, the target's last
    deposit: Deposit  # what was laid on the own table, for the neighbours


class Trail:
    def __init__(self, topomap: TopologicalMap, pheromone: PheromoneTable, max_len: int = 1024) -> None:
        self.topomap, self.pheromone = topomap, pheromone
        self.max_len = max_len  # places in one deposit at most (PheromoneDeposit's bound): the part nearest the target
        self.places: list[int] = []  # visited since the start, loop-erased
        self._index: dict[int, int] = {}  # place -> its position in places: a tick costs O(1), not O(len)
        self.deposited = False

    def visit(self, x: float, y: float, on_target: bool) -> TrailDeposit | None:
        """Record the place at (x, y); on first reaching the target, deposit and return what was laid."""
        place = self.topomap.nearest_place(x, y)
        k = self._index.get(place)
        if k is not None:
            for erased in self.places[k + 1:]:  # loop-erase
                del self._index[erased]
            del self.places[k + 1:]
        else:
            self._index[place] = len(self.places)
            self.places.append(place)
        if self.deposited or not on_target or len(self.places) < 2:
            return None
        self.deposited = True  # once: a robot that reached the target has said what it knows
        path = self.linked_run()
        if len(path) < 2:
            return None
        # aging by the path's length over the straight distance (docs/paper.md, "ACO on real maps"), as the colony does
        hops = normalised_hops(self.topomap.path_length(path),
                               math.dist(self.topomap.position(path[0]), self.topomap.position(path[-1])))
        return TrailDeposit(path, self.pheromone.deposit(path, hops=hops))

    def linked_run(self) -> list[int]:
        """The longest run of linked places ending at the last one (nearest_place may jump a link)."""
        path = [self.places[-1]]
        for a in reversed(self.places[:-1]):
            if path[0] not in self.topomap.neighbours(a) or len(path) >= self.max_len:
                break
            path.insert(0, a)
        return path
