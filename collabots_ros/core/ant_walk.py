"""The colony's array side: all ants walk at once over the padded neighbour arrays
(TopologicalMap.adjacency), and the greedy trail and the branching factor are read off the same arrays.
AntColony (aco.py) calls these once per iteration."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from collabots_ros.core.topomap import Adjacency


@dataclass
class Walk:
    """Where each ant of one walk ended, and the path it took."""

    status: np.ndarray  # per ant: 1 arrived, 2 dead end, 3 length cap, 4 bound
    stack: np.ndarray  # (ants, min(n, moves + 1)) places of each ant's path, first `depth` valid
    hop_weight: np.ndarray  # (ants, like stack) weight of the hop into stack[a, k]
    depth: np.ndarray
    backtracks: int

    def path(self, a: int) -> list[int]:
        return self.stack[a, :self.depth[a]].tolist()

    def length(self, a: int) -> float:
        return float(self.hop_weight[a, 1:self.depth[a]].sum())


ARRIVED, DEAD_END, LENGTH_CAP, BOUND = 1, 2, 3, 4


def walk_ants(adj: Adjacency, source: int, target: int, weights: np.ndarray, n_ants: int, max_moves: int,
              remaining: np.ndarray, rng: np.random.Generator, backtrack: bool, limit: float = math.inf) -> Walk:
    """All ants step at once (weights: tau^alpha * eta^beta per place and neighbour slot; remaining: h of
    every place); a move samples P ~ weights over the untried neighbours by an exponential race (argmax
    w_k / E_k with E_k ~ Exp(1) picks k with probability w_k / sum w), so a step is a handful of array
    operations and the random numbers come in blocks. An ant whose path weight g
    plus h(current) reaches `limit` ends there (BOUND): it can no longer arrive under the limit.
    The state of walking ants is kept compact (one entry per walking ant), so a step touches only them."""
    nbr_safe = adj.nbr_padded
    n, k = nbr_safe.shape
    nbr_flat, wgt_flat = nbr_safe.ravel(), adj.weight.ravel()
    width = n + 1
    cols = min(n, max_moves + 1)  # a path holds at most one place per move
    open_ = np.ones(n_ants * width)  # open_[a * width + j] = 1: ant a has not entered j; j = n is padding
    open_[n::width] = 0.0
    open_[source::width] = 0.0
    stack = np.empty((n_ants, cols), dtype=np.int64)
    hop_w = np.zeros((n_ants, cols))
    stack[:, 0] = source
    depth = np.ones(n_ants, dtype=np.int64)
    status = np.zeros(n_ants, dtype=np.int64)
    backtracks = 0
    if source == target:
        status[:] = ARRIVED
        return Walk(status, stack, hop_w, depth, 0)
    stack_flat, hop_flat = stack.ravel(), hop_w.ravel()
    # one test ends both arrivals and bounded ants: reach = h, +inf at the target
    reach = np.append(remaining, 0.0)
    reach[target] = math.inf
    act = np.arange(n_ants)  # ant of each walking slot
    base = act * width  # its row in open_
    at = act * cols + 1  # where its next place goes in stack_flat
    c = np.full(n_ants, source, dtype=np.int64)
    g = np.zeros(n_ants)
    row_k = np.arange(n_ants) * k
    block = 64
    inv_race = None
    for step in range(max_moves):
        m = act.size
        if m == 0:
            break
        t = step % block
        if t == 0:
            inv_race = 1.0 / np.maximum(rng.standard_exponential((block, n_ants, k)), 1e-300)
        key = weights[c]
        key *= open_[base[:, None] + nbr_safe[c]]
        key *= inv_race[t, :m]
        pick = key.argmax(axis=1)
        top = key.ravel()[row_k[:m] + pick]
        mv = slice(None)
        dead = None
        if not top.all():  # some ant has no untried neighbour
            stuck = top == 0.0
            mv = np.flatnonzero(~stuck)
            si = np.flatnonzero(stuck)
            if backtrack:
                backtracks += si.size
                at[si] -= 1  # pop the dead end; it stays tabu
                g[si] -= hop_flat[at[si]]
                dead = stuck & (at == act * cols)  # backed up past the source: nothing left to try
                live = si[~dead[si]]
                c[live] = stack_flat[at[live] - 1]
            else:
                dead = stuck
        slot = c[mv] * k + pick[mv]
        nx = nbr_flat[slot]
        hw = wgt_flat[slot]
        am = at[mv]
        stack_flat[am] = nx
        hop_flat[am] = hw
        at[mv] = am + 1
        g[mv] += hw
        open_[base[mv] + nx] = 0.0
        c[mv] = nx
        stop = g + reach[c] >= limit
        if dead is not None:
            stop |= dead
        if stop.any():
            fin = act[stop]
            status[fin] = np.where(c[stop] == target, ARRIVED, BOUND)
            if dead is not None:
                status[act[dead]] = DEAD_END
            depth[fin] = at[stop] - fin * cols
            keep = ~stop
            act, base, at, c, g = act[keep], base[keep], at[keep], c[keep], g[keep]
    status[act] = LENGTH_CAP
    depth[act] = at - act * cols
    return Walk(status, stack, hop_w, depth, backtracks)


def greedy_read_out(adj: Adjacency, source: int, target: int, tau: np.ndarray) -> tuple[list[int], float]:
    """greedy_trail on the arrays: max tau, ties: shorter link, then lower index; only the rows of
    the places it passes are read."""
    nbr_rows, w_rows = adj.rows
    e_rows = adj.edge_rows
    tl = tau.tolist()
    path, seen, cur = [source], {source}, source
    total = 0.0
    while cur != target:
        bt, bw, bj = -math.inf, math.inf, -1
        for j, w, e in zip(nbr_rows[cur], w_rows[cur], e_rows[cur]):
            if j < 0:  # padding comes last in a row
                break
            if j in seen:
                continue
            te = tl[e]
            if te > bt or (te == bt and (w < bw or (w == bw and j < bj))):
                bt, bw, bj = te, w, j
        if bj < 0:
            return [], math.inf
        path.append(bj)
        seen.add(bj)
        total += bw
        cur = bj
    return path, total


def branching_read_out(adj: Adjacency, n_places: int, trail: list[int], weights: np.ndarray,
                       lam: float = 0.05) -> float:
    """branching_factor on the arrays (the same rule the ants use)."""
    if len(trail) < 2:
        return math.nan
    pos = np.full(n_places + 1, np.iinfo(np.int64).max)
    pos[trail] = np.arange(len(trail))
    rows = np.asarray(trail[:-1])
    nb = np.where(adj.nbr[rows] >= 0, adj.nbr[rows], n_places)
    tabu = pos[nb] <= np.arange(len(rows))[:, None]
    w = np.where(tabu, 0.0, weights[rows])
    top = w.max(axis=1)
    has = top > 0
    if not has.any():
        return math.nan
    return float(np.mean(np.count_nonzero(w[has] >= lam * top[has, None], axis=1)))
