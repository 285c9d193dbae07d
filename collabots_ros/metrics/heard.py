"""Whom each robot heard against whom it should have heard, from ground-truth samples: a sender well inside
comm_range must be heard, one beyond comm_range plus a tolerance must not. Pure (used by
bench/bench_neighbours.py)."""
from __future__ import annotations

import math
import re

import numpy as np

# a robot's closing summary line: its id, the messages delivered to it and the senders it heard
SUMMARY = re.compile(r"robot (\d+): delivered (\d+),.*? heard \[([\d, ]*)\]")


def tolerance(max_speed: float, odom_noise: float, truth_rate: float, lag: float) -> float:
    """m either side of comm_range that a pair's judged distance can differ from its sampled one."""
    return 5.0 * math.sqrt(2.0) * odom_noise + 2.0 * max_speed * (0.5 / truth_rate + lag)


def pair_bounds(samples: list[tuple[list[int], np.ndarray]], comm_range: float, tol: float
                ) -> tuple[dict[int, set[int]], dict[int, set[int]]]:
    """From ground-truth samples (ids, (n, 2) positions): per robot, the must and the may senders."""
    must: dict[int, set[int]] = {}
    may: dict[int, set[int]] = {}
    for ids, xy in samples:
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        np.fill_diagonal(d, np.inf)
        for bound, sets in ((comm_range - tol, must), (comm_range + tol, may)):
            for a, b in zip(*np.nonzero(d <= bound)):
                sets.setdefault(ids[a], set()).add(ids[b])
    return must, may


def wrong_pairs(verdict: dict) -> tuple[int, int]:
    """How many (robot, sender) pairs a judge() verdict (or a row holding its missed and extra) found missed
    and extra."""
    return (sum(len(v) for v in verdict["missed"].values()), sum(len(v) for v in verdict["extra"].values()))


def judge(heard: dict[int, set[int]], must: dict[int, set[int]], may: dict[int, set[int]]) -> dict:
    """The senders each robot missed (in must, not heard) and heard in excess (heard, not in may)."""
    missed = {r: sorted(must.get(r, set()) - h) for r, h in heard.items()}
    extra = {r: sorted(h - may.get(r, set())) for r, h in heard.items()}
    return {"robots": len(heard),
            "must_pairs": sum(len(s) for s in must.values()),
            "heard_pairs": sum(len(h) for h in heard.values()),
            "band_pairs": sum(len(may.get(r, set()) - must.get(r, set())) for r in heard),
            "missed": {r: v for r, v in missed.items() if v},
            "extra": {r: v for r, v in extra.items() if v}}
