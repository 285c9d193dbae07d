"""Robot nodes packed K to a process, at the world's real time: this tree against another checkout, side by side.

For each (N robots, K nodes per process) both trees run the same bench scenario (bench_swarm.scenario_for),
one after the other: achieved real-time factor, CPU per robot node, swarm messages delivered per robot per
sim s within comm_range, and the UDP datagrams the kernel dropped for full receive buffers. Writes
docs/_bench_packed.md and docs/img/packed.png.

    git worktree add /tmp/before <commit> && (cd /tmp/before && make setup)
    .venv/bin/python -m bench.bench_packed --before /tmp/before --specs 20x1 20x5 20x20 40x4 40x20 200x20
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from bench.common import ROOT, commit, machine
from bench import bench_swarm


def spec(text: str) -> tuple[int, int]:
    try:
        n, k = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not NxK: {text!r}") from None
    if n < 1 or k < 1:
        raise argparse.ArgumentTypeError(f"N and K must be >= 1: {text!r}")
    return n, k


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    specs = sorted({(r["n"], r["k"]) for r in rows})
    labels = [f"N={n}\nK={k}" for n, k in specs]
    x = range(len(specs))
    for tree, dx, colour in (("before", -0.2, "tab:grey"), ("after", 0.2, "tab:blue")):
        by = {(r["n"], r["k"]): r for r in rows if r["tree"] == tree}
        for ax, key in zip(axes, ("delivered", "cpu_node", "rtf")):
            ax.bar([i + dx for i in x], [by[s][key] if s in by else 0 for s in specs], 0.4, color=colour, label=tree)
    for ax, title in zip(axes, ("delivered per robot per sim s", "CPU s per robot node per sim s",
                                "achieved real-time factor")):
        ax.set_xticks(list(x), labels, fontsize=8)
        ax.set_title(title, fontsize=10)
    axes[2].axhline(1.0, color="black", lw=0.8)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"bench/bench_packed.py, {os.cpu_count()} cores, world at 1x real time asked", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write(rows: list[dict], a, trees: dict[str, str], load0: tuple[float, float, float]) -> None:
    load1 = os.getloadavg()
    lines = ["## Packed robot processes at real time (bench/bench_packed.py)", "",
             (f"Machine: {machine()}. Load average (1, 5, 15 min) {load0[0]:.1f}/{load0[1]:.1f}/"
              f"{load0[2]:.1f} at the start, {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} at the end; each row gives "
              f"the 1-min load when it ended (the run's own processes). World at real_time_factor "
              f"{a.real_time_factor:g}, {a.duration:g} sim s per run, bench_swarm's scenario (constant density), the "
              f"defaults. before = {trees['before']} (one set of swarm subscriptions per robot node, the default "
              f"UDP receive buffer); after = {trees['after']} (one set per process shared by its nodes, drained "
              "each callback; 4 MB receive buffer). Each (N, K) runs before, then after. UDP drops = datagrams the "
              "kernel dropped for a full socket receive buffer during the run."), "",
             "| robots | nodes/process | tree | achieved RTF | CPU per robot node [s/sim s] | delivered /robot/s "
             "| UDP drops | load |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']} | {r['k']} | {r['tree']} | {r['rtf']:.2f} | {r['cpu_node']:.3f} | "
                     f"{r['delivered']:.1f} | {r['udp_drops']} | {r['load']:.0f} |")
    lines.append("")
    for n, k in a.specs:
        pair = {r["tree"]: r for r in rows if (r["n"], r["k"]) == (n, k)}
        b, f = pair.get("before"), pair.get("after")
        if b and f and b["cpu_node"] > 0 and b["delivered"] > 0 and b["rtf"] > 0:
            lines.append(f"- N={n}, K={k}: after / before = delivered {f['delivered'] / b['delivered']:.2f}, CPU per "
                         f"node {f['cpu_node'] / b['cpu_node']:.2f}, RTF {f['rtf'] / b['rtf']:.2f}")
    after1 = {r["n"]: r for r in rows if r["tree"] == "after" and r["k"] == 1}
    for r in rows:
        if r["tree"] == "after" and r["k"] > 1 and r["n"] in after1 and after1[r["n"]]["delivered"] > 0:
            lines.append(f"- after, N={r['n']}: K={r['k']} delivers {r['delivered'] / after1[r['n']]['delivered']:.2f} "
                         "of K=1")
    lines.append(f"- Figure: [img/{Path(a.png).name}](img/{Path(a.png).name}).")
    Path(a.out).write_text("\n".join(lines) + "\n")
    figure(rows, Path(a.png))
    print("\n".join(lines))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path, help="a checkout of the earlier tree, set up (make setup)")
    ap.add_argument("--specs", type=spec, nargs="+", default=[spec(s) for s in ("20x1", "20x5", "20x20", "40x4",
                                                                                 "40x20", "200x20")])
    ap.add_argument("--duration", type=float, default=10.0, help="sim s per run [10]")
    ap.add_argument("--real-time-factor", type=float, default=1.0, help="the world's pace [1.0]")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_packed.md"))
    ap.add_argument("--png", default=str(ROOT / "docs" / "img" / "packed.png"))
    a = ap.parse_args()
    python = a.before / ".venv" / "bin" / "python"
    if not python.exists():
        ap.error(f"{python} not found: set the checkout up first (make setup)")
    if a.duration <= 0 or a.real_time_factor <= 0:
        ap.error("--duration and --real-time-factor must be > 0")
    trees = {"before": commit(a.before), "after": commit(ROOT)}
    load0 = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-packed-") as tmp:
        for i, (n, k) in enumerate(a.specs):
            for tree, py in (("before", str(python)), ("after", sys.executable)):
                print(f"[{i + 1}/{len(a.specs)}] N={n} K={k} {tree} ...", flush=True)
                sub = Path(tmp) / tree
                sub.mkdir(exist_ok=True)
                row = bench_swarm.run(n, k, "after", a.duration, a.real_time_factor, sub, python=py)
                row["tree"] = tree
                print(f"   rtf {row['rtf']:.2f}, cpu/node {row['cpu_node']:.3f}, delivered {row['delivered']:.1f}/s, "
                      f"UDP drops {row['udp_drops']}, wall {row['wall']:.0f} s, load {row['load']:.1f}", flush=True)
                rows.append(row)
                write(rows, a, trees, load0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
