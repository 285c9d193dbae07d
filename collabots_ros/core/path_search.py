"""Local search on one ant path (ACOParams.shortcut, ACOParams.tube): shorter paths between the same ends,
never longer than the path found."""
from __future__ import annotations

import numpy as np

from collabots_ros.core.topomap import Adjacency, TopologicalMap, dijkstra


def shortcut_path(topomap: TopologicalMap, path: list[int]) -> list[int]:
    """Local search on one path: from each place jump to the latest later place of the path that one link
    reaches more cheaply than the path does (the path stays simple, its weight never grows)."""
    if len(path) < 3:
        return list(path)
    adj = topomap.adjacency()
    p = np.asarray(path, dtype=np.int64)
    pos = np.full(topomap.n_places + 1, -1, dtype=np.int64)
    pos[p] = np.arange(len(p))
    nb = adj.nbr[p]
    later = pos[np.where(nb >= 0, nb, topomap.n_places)]  # (L, K): path position of each neighbour, -1 off it
    cum = np.concatenate(([0.0], np.cumsum(hop_weights(adj, p))))
    rows = np.arange(len(p))[:, None]
    gain = np.where(later > rows + 1, cum[np.maximum(later, 0)] - cum[rows] - adj.weight[p], -np.inf)
    jump = np.where(gain > 0.0, later, rows + 1).max(axis=1)  # the latest cheaper jump, else the next place
    out, i, last = [path[0]], 0, len(path) - 1
    jl = jump.tolist()
    while i < last:
        i = jl[i]
        out.append(path[i])
    return out


def hop_weights(adj: Adjacency, p: np.ndarray) -> np.ndarray:
    """Weights of the hops p[0] -> p[1] -> ... (each hop must be a link)."""
    slot = np.argmax(adj.nbr[p[:-1]] == p[1:, None], axis=1)
    return adj.weight[p[:-1], slot]


def tube_path(topomap: TopologicalMap, path: list[int], radius: int = 2) -> list[int]:
    """Local search on one path: the shortest path between its ends among the places at most `radius`
    links from it (a tube around the path; radius 0: the path's own places). Never longer than `path`;
    it straightens a path inside the rooms and past the obstacles it already passes, and changes a door
    only where another one lies within the tube."""
    if len(path) < 3:
        return list(path)
    adj = topomap.adjacency()
    n = topomap.n_places
    inside = np.zeros(n + 1, dtype=bool)
    inside[path] = True
    frontier = np.asarray(path, dtype=np.int64)
    for _ in range(radius):
        nb = adj.nbr[frontier].ravel()
        nb = np.unique(nb[nb >= 0])
        nb = nb[~inside[nb]]
        if nb.size == 0:
            break
        inside[nb] = True
        frontier = nb
    nbr, wgt = adj.rows
    ok = inside.tolist()
    route, _ = dijkstra(path[0], path[-1], lambda u: ((v, w) for v, w in zip(nbr[u], wgt[u]) if v >= 0 and ok[v]))
    return route if route else list(path)  # no route cannot happen (the path itself lies in the tube)
