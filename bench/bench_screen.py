"""Benchmark: the neighbour screen of a packed robot process, one member at a time against all at once.

In lockstep a process hands each period's held swarm samples to its K nodes (FanOut.deliver). screen() checks
each sample against each member in Python; screen_all() (what deliver uses) checks it against every member at
once with numpy. Both deliver the same (test_filtered.py). K members sit at random in a square arena of
3 m^2 per robot of an N-robot swarm (the default density), comm_range 1.5 m; the samples are RobotStates
from N senders placed the same way, so about as many are in range as in a real run of that size. CPU s
(time.process_time) per sample, the median of --repeats; the ratio is of the two, measured side by side.

    python -m bench.bench_screen [--cases 100x200,125x1000] [--samples 2000] [--repeats 5]
Writes docs/_bench_screen.md.
"""
from __future__ import annotations

import argparse
import math
import random
import statistics
import sys
import time
from pathlib import Path

from bench.common import ROOT, commit, emit, load_average, machine


def setup(k: int, n: int, samples: int, seed: int):
    from collabots_msgs.msg import RobotState
    from rclpy.serialization import serialize_message

    from collabots_ros.nodes.screen import Member
    from collabots_ros.trust.neighbourhood import FilterBox
    rng = random.Random(seed)
    side = math.sqrt(3.0 * n)
    hits = [0]

    def got(_msg):
        hits[0] += 1
    members = []
    for i in range(k):
        m = Member(FilterBox(1.5, 0.5), {"/swarm/pose": got}, own_id=i)
        m.update(rng.uniform(0, side), rng.uniform(0, side))
        members.append(m)
    senders = [(rng.uniform(0, side), rng.uniform(0, side)) for _ in range(n)]
    data = []
    for j in range(samples):
        rid = j % n
        x, y = senders[rid]
        data.append((serialize_message(RobotState(robot_id=rid, x=x, y=y)), RobotState, "/swarm/pose"))
    return members, data, hits


def measure(k: int, n: int, samples: int, repeats: int) -> dict:
    from collabots_ros.nodes.screen import screen, screen_all
    each, together, delivered = [], [], None
    for r in range(repeats):
        members, data, hits = setup(k, n, samples, r)
        t0 = time.process_time()
        for d, t, name in data:
            screen(d, t, name, members)
        each.append((time.process_time() - t0) / samples)
        first = hits[0]
        t0 = time.process_time()
        screen_all(data, members)
        together.append((time.process_time() - t0) / samples)
        assert hits[0] == 2 * first, "the two screens delivered differently"
        delivered = first / samples
    return {"k": k, "n": n, "each_us": statistics.median(each) * 1e6, "all_us": statistics.median(together) * 1e6,
            "delivered": delivered}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="12x12,25x50,50x100,100x200,125x1000,500x1000",
                    help="KxN: members in the process, robots in the swarm [12x12,25x50,50x100,100x200,125x1000,500x1000]")
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_screen.md"))
    a = ap.parse_args()
    try:
        cases = [tuple(int(v) for v in c.split("x")) for c in a.cases.split(",")]
        assert all(len(c) == 2 and 1 <= c[0] <= c[1] for c in cases)
    except (ValueError, AssertionError):
        ap.error(f"--cases takes KxN pairs with 1 <= K <= N, e.g. 125x1000 (got {a.cases!r})")
    if a.samples < 1 or a.repeats < 1:
        ap.error("--samples and --repeats must be >= 1")
    load = load_average()
    rows = []
    for k, n in cases:
        print(f"{k} members, {n} robots ...", flush=True)
        rows.append(measure(k, n, a.samples, a.repeats))
    lines = ["### The neighbour screen, one member at a time against all at once (bench/bench_screen.py)", "",
             f"Machine: {machine()}; load {load:.1f} at the start; commit {commit()}. {a.samples} RobotStates per "
             f"repeat, median of {a.repeats}; CPU µs per sample handed to a process of K members in an N-robot "
             "swarm at the default density (delivered: the members each sample reached, on average).", "",
             "| members (K) | robots (N) | screen, per member (µs per sample) | screen_all (µs per sample) | ratio | "
             "delivered per sample |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['k']} | {r['n']} | {r['each_us']:.1f} | {r['all_us']:.1f} | "
                     f"{r['each_us'] / r['all_us']:.2f}x | {r['delivered']:.2f} |")
    emit(lines, a.write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
