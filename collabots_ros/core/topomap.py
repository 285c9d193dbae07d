"""Discrete topological map: places (nodes with positions) and traversable links (edges).

The paper recommends the "Discrete Topological" representation because a swarm forms a topology
itself. A link has a geometric length and a traversal cost multiplier (>= 1) from terrain; its
weight, the quantity every search here minimises, is length * cost. Dijkstra is the reference.
"""
from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

Edge = tuple[int, int]


def edge_key(i: int, j: int) -> Edge:
    """Links are undirected: one canonical key (min, max) per place pair."""
    return (i, j) if i < j else (j, i)


@dataclass(frozen=True)
class Place:
    index: int
    x: float
    y: float


@dataclass
class Link:
    i: int
    j: int
    length: float
    cost: float = 1.0
    blocked: bool = False

    @property
    def weight(self) -> float:
        """Traversal effort = geometric length * terrain cost multiplier."""
        return self.length * self.cost


class TopologicalMap:
    """Graph of places and links; callable-based construction so any scenario can feed it."""

    def __init__(self) -> None:
        self._places: list[Place] = []
        self._xy: list[tuple[float, float]] = []
        self._links: dict[Edge, Link] = {}
        self._adj: list[dict[int, Link]] = []
        self._xy_array: np.ndarray | None = None

    # ---- construction -------------------------------------------------------------------------
    def add_place(self, x: float, y: float) -> int:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"place position must be finite, got ({x}, {y})")
        index = len(self._places)
        self._places.append(Place(index, float(x), float(y)))
        self._xy.append((float(x), float(y)))
        self._adj.append({})
        self._xy_array = None
        return index

    def add_link(self, i: int, j: int, cost: float = 1.0, length: float | None = None) -> Link:
        self._check_place(i)
        self._check_place(j)
        if i == j:
            raise ValueError(f"link endpoints must differ, got i = j = {i}")
        if not (cost >= 1.0 and math.isfinite(cost)):
            raise ValueError(f"link cost must be a finite multiplier >= 1, got {cost}")
        if length is None:
            length = math.dist(self._xy[i], self._xy[j])
        if not (length > 0.0 and math.isfinite(length)):
            raise ValueError(f"link length must be finite and > 0, got {length}")
        link = Link(min(i, j), max(i, j), float(length), float(cost))
        self._links[edge_key(i, j)] = link
        self._adj[i][j] = link
        self._adj[j][i] = link
        return link

    @classmethod
    def grid(
        cls,
        x_min: float,
        y_min: float,
        x_max: float,
        y_max: float,
        spacing: float,
        blocked: Callable[[float, float], bool] | None = None,
        cost: Callable[[float, float, float, float], float] | None = None,
        diagonal: bool = True,
    ) -> TopologicalMap:
        """Lattice of places every `spacing` metres; blocked(x, y) removes a place, cost(...) -> inf a link.

        A diagonal link is only made when both orthogonal corner places exist, so paths never cut
        the corner of an obstacle.
        """
        if not (spacing > 0.0 and math.isfinite(spacing)):
            raise ValueError(f"spacing must be finite and > 0, got {spacing}")
        if not (x_max >= x_min and y_max >= y_min):
            raise ValueError(f"grid bounds must satisfy x_min <= x_max and y_min <= y_max")
        nx = int(math.floor((x_max - x_min) / spacing + 1e-9)) + 1
        ny = int(math.floor((y_max - y_min) / spacing + 1e-9)) + 1
        topomap = cls()
        index: dict[tuple[int, int], int] = {}
        for gy in range(ny):
            for gx in range(nx):
                x, y = x_min + gx * spacing, y_min + gy * spacing
                if blocked is not None and blocked(x, y):
                    continue
                index[(gx, gy)] = topomap.add_place(x, y)
        steps = [(1, 0), (0, 1)] + ([(1, 1), (1, -1)] if diagonal else [])
        for (gx, gy), a in index.items():
            for dx, dy in steps:
                b = index.get((gx + dx, gy + dy))
                if b is None:
                    continue
                if dx and dy and ((gx + dx, gy) not in index or (gx, gy + dy) not in index):
                    continue
                multiplier = 1.0
                if cost is not None:
                    pa, pb = topomap._places[a], topomap._places[b]
                    multiplier = float(cost(pa.x, pa.y, pb.x, pb.y))
                    if math.isinf(multiplier) and multiplier > 0:
                        continue  # impassable terrain: no link at all
                    if not (multiplier >= 1.0):
                        raise ValueError(f"cost must return a multiplier >= 1 or inf, got {multiplier}")
                topomap.add_link(a, b, cost=multiplier)
        return topomap

    # ---- queries ------------------------------------------------------------------------------
    @property
    def n_places(self) -> int:
        return len(self._places)

    @property
    def places(self) -> Sequence[Place]:
        return tuple(self._places)

    def position(self, i: int) -> tuple[float, float]:
        self._check_place(i)
        return self._xy[i]

    def links(self, include_blocked: bool = False) -> list[Link]:
        return [k for k in self._links.values() if include_blocked or not k.blocked]

    def link(self, i: int, j: int) -> Link:
        try:
            return self._links[edge_key(i, j)]
        except KeyError:
            raise ValueError(f"no link between places {i} and {j}") from None

    def has_link(self, i: int, j: int) -> bool:
        return edge_key(i, j) in self._links

    def weight(self, i: int, j: int) -> float:
        """Traversal effort of link (i, j); inf when the link is blocked."""
        link = self.link(i, j)
        return math.inf if link.blocked else link.weight

    def neighbours(self, i: int) -> list[int]:
        """Places reachable from i over one unblocked link."""
        self._check_place(i)
        return [j for j, link in self._adj[i].items() if not link.blocked]

    def nearest_place(self, x: float, y: float) -> int:
        """A robot localises to its nearest place (Euclidean)."""
        if not self._places:
            raise ValueError("nearest_place on an empty map")
        if self._xy_array is None:
            self._xy_array = np.asarray(self._xy, dtype=float)
        d2 = np.sum((self._xy_array - np.array([x, y], dtype=float)) ** 2, axis=1)
        return int(np.argmin(d2))

    def block_link(self, i: int, j: int) -> None:
        self.link(i, j).blocked = True

    def unblock_link(self, i: int, j: int) -> None:
        self.link(i, j).blocked = False

    def path_length(self, path: Iterable[int]) -> float:
        """Sum of link weights along a place sequence; inf if a hop is blocked or missing."""
        nodes = list(path)
        total = 0.0
        for a, b in zip(nodes, nodes[1:]):
            if not self.has_link(a, b):
                return math.inf
            total += self.weight(a, b)
        return total

    def shortest_path(self, a: int, b: int) -> tuple[list[int], float]:
        """Dijkstra over unblocked links; ([], inf) when b cannot be reached from a."""
        self._check_place(a)
        self._check_place(b)
        dist = {a: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, a)]
        done: set[int] = set()
        while heap:
            d, u = heapq.heappop(heap)
            if u in done:
                continue
            if u == b:
                break
            done.add(u)
            for v, link in self._adj[u].items():
                if link.blocked or v in done:
                    continue
                nd = d + link.weight
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, v))
        if b not in dist:
            return [], math.inf
        path = [b]
        while path[-1] != a:
            path.append(prev[path[-1]])
        return path[::-1], dist[b]

    def _check_place(self, i: int) -> None:
        if not (isinstance(i, (int, np.integer)) and 0 <= i < len(self._places)):
            raise ValueError(f"place index {i!r} out of range 0..{len(self._places) - 1}")
