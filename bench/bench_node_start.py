"""Benchmark: K robot nodes starting in one process (`robot --ids ...`), this tree against a git revision side
by side: wall s until every node has said it is up, and the process's RSS then. The arena is the one
`large` scaled to 1000 robots (54.8 m square), where each node's topological map has 110 x 110 places.
No world runs: the nodes only start. Prints and writes docs/_bench_node_start.md.

    python -m bench.bench_node_start [--nodes 50] [--repeats 2] [--baseline REV]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, baseline_tree, commit, emit, load_average, machine, rss_mb, wait_for_idle

BASELINE = "b3bc763"  # the last commit before the nodes of a process shared their map
ARENA = 54.8  # m, large.yaml scaled to 1000 robots
DOMAIN = 96


def start(tree: Path, nodes: int) -> tuple[float, float]:
    from collabots_ros.processes import isolated_env
    env = dict(isolated_env(DOMAIN), PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "collabots_ros.nodes.robot", "--ids", ",".join(map(str, range(nodes))), "--ros-args",
           "--params-file", str(ROOT / "config" / "robot.yaml"), "-p", f"arena_width:={ARENA}",
           "-p", f"arena_height:={ARENA}"]
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    up, tail = 0, []
    assert p.stderr is not None
    for line in p.stderr:
        tail = (tail + [line.rstrip()])[-3:]
        if " up: comm_range" in line:
            up += 1
            if up == nodes:
                break
    took = time.monotonic() - t0
    rss = rss_mb(p.pid)
    p.kill()
    p.wait()
    if rss is None or up < nodes:
        sys.exit(f"bench_node_start: the robot process of {tree} ended before its nodes were up: {tail}")
    return took, rss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--baseline", default=BASELINE, help=f"git revision measured as 'before' [{BASELINE}]")
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_node_start.md"))
    args = ap.parse_args()
    if not 1 <= args.nodes <= 1024:
        sys.exit(f"bench_node_start: --nodes must be in 1..1024 (got {args.nodes})")
    load0 = wait_for_idle()
    with tempfile.TemporaryDirectory() as tmp:
        before = baseline_tree(args.baseline, Path(tmp), "bench_node_start")
        got: dict[str, list[tuple[float, float]]] = {"before": [], "after": []}
        for _ in range(max(1, args.repeats)):  # alternate, so load changes hit both alike
            got["before"].append(start(before, args.nodes))
            got["after"].append(start(ROOT, args.nodes))
            print({k: v[-1] for k, v in got.items()}, flush=True)
    med = {k: (statistics.median(t for t, _ in v), statistics.median(m for _, m in v)) for k, v in got.items()}
    lines = ["### Robot nodes starting in one process (bench/bench_node_start.py)", "",
             f"Machine: {machine()}. {args.nodes} nodes in one `robot --ids` process, arena {ARENA} m square; before = "
             f"commit {args.baseline} (a map per node), after = commit {commit()} (one shared map per process). Medians of "
             f"{args.repeats}, alternating. Load average {load0:.1f} at the start, {load_average():.1f} at the end.", "",
             "| | wall s until all are up | RSS MB | RSS MB per node |", "|---|---|---|---|"]
    for k, (t, m) in med.items():
        lines.append(f"| {k} | {t:.1f} | {m:.0f} | {m / args.nodes:.1f} |")
    lines.append(f"| after / before | {med['after'][0] / med['before'][0]:.2f} | {med['after'][1] / med['before'][1]:.2f} | |")
    emit(lines, args.write)


if __name__ == "__main__":
    main()
