"""The chain's heading: each linked member averages its vote with its linked neighbours' (local consensus).

    h_i <- arg( e^{i h_i} + sum_{j linked} e^{i h_j} + vote_self e^{i s_i} )

s_i is the member's own idea of the way across (the call's crossing direction, else its light slope),
left out once the chain drives so that the members converge on one heading.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def circular_mean(angles: list[float], weights: list[float] | None = None) -> float:
    """arg(sum w_k e^{i a_k}); nan for no angles or a zero resultant."""
    if not angles:
        return math.nan
    w = np.ones(len(angles)) if weights is None else np.asarray(weights, dtype=float)
    a = np.asarray(angles, dtype=float)
    s, c = float(np.sum(w * np.sin(a))), float(np.sum(w * np.cos(a)))
    return math.nan if math.hypot(s, c) < 1e-12 else math.atan2(s, c)


def vote(own_vote: float, yaw: float, linked_votes: Iterable[float], own_heading: float,
         vote_self: float) -> float:
    """The next heading vote; own_heading nan leaves that term out, and a nan result falls back to yaw."""
    angles, weights = [own_vote if math.isfinite(own_vote) else yaw], [1.0]
    for hv in linked_votes:
        if math.isfinite(hv):
            angles.append(hv)
            weights.append(1.0)
    if math.isfinite(own_heading):
        angles.append(own_heading)
        weights.append(vote_self)
    h = circular_mean(angles, weights)
    return h if math.isfinite(h) else yaw
