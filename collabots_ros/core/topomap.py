"""Discrete topological map: places (nodes with positions) and traversable links (edges).

The paper recommends the "Discrete Topological" representation because a swarm forms a topology
itself. A link has a geometric length and a traversal cost multiplier (>= 1) from terrain; its
weight, the quantity every search here minimises, is length * cost. Dijkstra is the reference.
"""
from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

Edge = tuple[int, int]


@dataclass(frozen=True)
class Lattice:
    """Where a grid-built map's places sit: cells[row, col] = place index, -1 for a blocked cell."""

    x0: float
    y0: float
    spacing: float
    cells: np.ndarray


@dataclass(frozen=True)
class Adjacency:
    """Neighbour lists as padded arrays, row i = place i; padding has nbr -1, weight inf, edge -1."""

    nbr: np.ndarray     # (n, K) int: neighbour place
    weight: np.ndarray  # (n, K) float: link weight (inf: padding or blocked)
    edge: np.ndarray    # (n, K) int: index into `edges`
    edges: list[Edge]   # canonical (min, max) keys, one per link
    index: dict[Edge, int]

    @cached_property
    def rows(self) -> tuple[list[list[int]], list[list[float]]]:
        """nbr and weight as nested lists: a Python loop over them (a Dijkstra) is faster than over arrays."""
        return self.nbr.tolist(), self.weight.tolist()

    @cached_property
    def edge_rows(self) -> list[list[int]]:
        """edge as nested lists, beside `rows` (the greedy read-out walks them in Python)."""
        return self.edge.tolist()

    @cached_property
    def nbr_padded(self) -> np.ndarray:
        """nbr with the padding pointing at place n: an index into per-place arrays of length n + 1."""
        return np.where(self.nbr >= 0, self.nbr, len(self.nbr))

    @classmethod
    def build(cls, topomap: TopologicalMap) -> Adjacency:
        n = topomap.n_places
        rows = [[(j, link) for j, link in topomap._adj[i].items() if not link.blocked] for i in range(n)]
        k = max((len(r) for r in rows), default=0) or 1
        nbr = np.full((n, k), -1, dtype=np.int64)
        weight = np.full((n, k), np.inf)
        edge = np.full((n, k), -1, dtype=np.int64)
        edges: list[Edge] = []
        index: dict[Edge, int] = {}
        for i, row in enumerate(rows):
            for c, (j, link) in enumerate(row):
                key = edge_key(i, j)
                e = index.get(key)
                if e is None:
                    e = index[key] = len(edges)
                    edges.append(key)
                nbr[i, c], weight[i, c], edge[i, c] = j, link.weight, e
        return cls(nbr, weight, edge, edges, index)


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


_SHARED_GRIDS: dict[tuple[float, float, float, float, float], TopologicalMap] = {}  # shared_grid's maps


class TopologicalMap:
    """Graph of places and links; callable-based construction so any scenario can feed it."""

    def __init__(self) -> None:
        self._places: list[Place] = []
        self._xy: list[tuple[float, float]] = []
        self._links: dict[Edge, Link] = {}
        self._adj: list[dict[int, Link]] = []
        self._xy_array: np.ndarray | None = None
        self._lattice: Lattice | None = None  # set by grid constructors: O(1) cell <-> place
        self._arrays: Adjacency | None = None  # cached padded neighbour arrays (the colony's hot path)
        self._shared = False  # a shared_grid map: read-only

    # ---- construction -------------------------------------------------------------------------
    def _writable(self) -> None:
        if self._shared:
            raise ValueError("this map is shared (TopologicalMap.shared_grid): it cannot change; build one with grid")

    def add_place(self, x: float, y: float) -> int:
        self._writable()
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"place position must be finite, got ({x}, {y})")
        index = len(self._places)
        self._places.append(Place(index, float(x), float(y)))
        self._xy.append((float(x), float(y)))
        self._adj.append({})
        self._xy_array = None
        self._lattice = None  # a place off the lattice: cells no longer map 1:1
        self._arrays = None
        return index

    def add_link(self, i: int, j: int, cost: float = 1.0, length: float | None = None) -> Link:
        self._writable()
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
        self._arrays = None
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
            raise ValueError("grid bounds must satisfy x_min <= x_max and y_min <= y_max")
        nx = math.floor((x_max - x_min) / spacing + 1e-9) + 1
        ny = math.floor((y_max - y_min) / spacing + 1e-9) + 1
        free = np.ones((ny, nx), dtype=bool)
        if blocked is not None:
            for gy in range(ny):
                for gx in range(nx):
                    free[gy, gx] = not blocked(x_min + gx * spacing, y_min + gy * spacing)
        return cls._from_lattice(free, x_min, y_min, spacing, cost, diagonal)

    @classmethod
    def shared_grid(cls, x_min: float, y_min: float, x_max: float, y_max: float, spacing: float) -> TopologicalMap:
        """grid(x_min, y_min, x_max, y_max, spacing), one read-only instance per process for the same
        arguments: the robot nodes of a packed process share their arena's map (each keeps its own pheromone
        table). Building it was half of a robot node's start-up in a 1000-robot run (docs/scaling.md)."""
        key = (float(x_min), float(y_min), float(x_max), float(y_max), float(spacing))
        got = _SHARED_GRIDS.get(key)
        if got is None:
            got = cls.grid(*key)
            got.adjacency()  # the cached arrays too, before anyone reads them
            got._shared = True
            _SHARED_GRIDS[key] = got
        return got

    @classmethod
    def from_occupancy(
        cls,
        free: np.ndarray,
        spacing: float = 1.0,
        origin: tuple[float, float] = (0.0, 0.0),
        cost: Callable[[float, float, float, float], float] | None = None,
        diagonal: bool = True,
    ) -> TopologicalMap:
        """Map from an occupancy grid: free[row, col] True where a robot can be; cell (row, col) is the
        place at (origin_x + col * spacing, origin_y + row * spacing). Same link rules as grid()."""
        arr = np.asarray(free)
        if arr.ndim != 2 or arr.size == 0:
            raise ValueError(f"occupancy grid must be a non-empty 2-D array, got shape {arr.shape}")
        if arr.dtype != bool:
            raise ValueError(f"occupancy grid must be a bool array (True = free), got dtype {arr.dtype}")
        if not (spacing > 0.0 and math.isfinite(spacing)):
            raise ValueError(f"spacing must be finite and > 0, got {spacing}")
        return cls._from_lattice(arr, float(origin[0]), float(origin[1]), float(spacing), cost, diagonal)

    @classmethod
    def from_movingai(cls, path: str | Path, spacing: float = 1.0, diagonal: bool = True) -> TopologicalMap:
        """Map from a Moving AI benchmark .map file (octile; '.', 'G', 'S' free): place of cell (x, y) =
        column x, row y, as the .scen files count them."""
        from collabots_ros.core.movingai import read_map

        return cls.from_occupancy(read_map(path), spacing=spacing, diagonal=diagonal)

    @classmethod
    def _from_lattice(cls, free, x_min, y_min, spacing, cost, diagonal) -> TopologicalMap:
        ny, nx = free.shape
        topomap = cls()
        index: dict[tuple[int, int], int] = {}
        cells = np.full((ny, nx), -1, dtype=np.int64)
        for gy, gx in zip(*np.nonzero(free)):
            gx, gy = int(gx), int(gy)
            index[(gx, gy)] = cells[gy, gx] = topomap.add_place(x_min + gx * spacing, y_min + gy * spacing)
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
        topomap._lattice = Lattice(x_min, y_min, spacing, cells)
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
        """A robot localises to its nearest place (Euclidean): O(1) on a lattice map when the nearest
        lattice point is a place, a vectorised scan otherwise (off-lattice maps, inside obstacles)."""
        if not self._places:
            raise ValueError("nearest_place on an empty map")
        lat = self._lattice
        if lat is not None and math.isfinite(x) and math.isfinite(y):
            ny, nx = lat.cells.shape
            gx = min(max(math.floor((x - lat.x0) / lat.spacing + 0.5), 0), nx - 1)
            gy = min(max(math.floor((y - lat.y0) / lat.spacing + 0.5), 0), ny - 1)
            i = int(lat.cells[gy, gx])
            if i >= 0:
                return i
        if self._xy_array is None:
            self._xy_array = np.asarray(self._xy, dtype=float)
        d2 = np.sum((self._xy_array - np.array([x, y], dtype=float)) ** 2, axis=1)
        return int(np.argmin(d2))

    def place_at_cell(self, col: int, row: int) -> int | None:
        """Place of lattice cell (col, row) (Moving AI x, y), None if the cell is blocked: O(1)."""
        lat = self._require_lattice()
        ny, nx = lat.cells.shape
        if not (0 <= col < nx and 0 <= row < ny):
            raise ValueError(f"cell ({col}, {row}) outside the {nx} x {ny} lattice")
        i = int(lat.cells[row, col])
        return i if i >= 0 else None

    def cell_of(self, i: int) -> tuple[int, int]:
        """Lattice cell (col, row) of place i: O(1)."""
        lat = self._require_lattice()
        x, y = self.position(i)
        return round((x - lat.x0) / lat.spacing), round((y - lat.y0) / lat.spacing)

    @property
    def lattice(self) -> Lattice | None:
        """Cell <-> place table of a grid-built map (None once places were added off the lattice)."""
        return self._lattice

    def adjacency(self) -> Adjacency:
        """Padded neighbour arrays (cached until a link changes): the vectorised colony reads these."""
        if self._arrays is None:
            self._arrays = Adjacency.build(self)
        return self._arrays

    def block_link(self, i: int, j: int) -> None:
        self._writable()
        self.link(i, j).blocked = True
        self._arrays = None

    def unblock_link(self, i: int, j: int) -> None:
        self._writable()
        self.link(i, j).blocked = False
        self._arrays = None

    def path_length(self, path: Iterable[int]) -> float:
        """Sum of link weights along a place sequence; inf if a hop is blocked or missing."""
        nodes = list(path)
        total = 0.0
        for a, b in itertools.pairwise(nodes):
            if not self.has_link(a, b):
                return math.inf
            total += self.weight(a, b)
        return total

    def shortest_path(self, a: int, b: int) -> tuple[list[int], float]:
        """Dijkstra over unblocked links; ([], inf) when b cannot be reached from a."""
        self._check_place(a)
        self._check_place(b)
        adj = self._adj
        return dijkstra(a, b, lambda u: ((v, link.weight) for v, link in adj[u].items() if not link.blocked))

    def _require_lattice(self) -> Lattice:
        if self._lattice is None:
            raise ValueError("this map was not built on a lattice (grid, from_occupancy, from_movingai)")
        return self._lattice

    def _check_place(self, i: int) -> None:
        if not (isinstance(i, (int, np.integer)) and 0 <= i < len(self._places)):
            raise ValueError(f"place index {i!r} out of range 0..{len(self._places) - 1}")


def dijkstra(a: int, b: int, links: Callable[[int], Iterable[tuple[int, float]]]) -> tuple[list[int], float]:
    """Shortest path a -> b and its weight; links(u) yields (v, weight) of the links u may take, in a fixed
    order (ties go to the first pushed). ([], inf) when b cannot be reached."""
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
        for v, w in links(u):
            if v in done:
                continue
            nd = d + w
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
