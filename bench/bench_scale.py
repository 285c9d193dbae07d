"""Benchmark: the whole swarm against its size, 10 to 1000 robots, in lockstep, configurations side by side.

Each row is one `swarm --scenario large --robots N --scale-arena` run (so every count has the default
scenario's density, 3 m^2 per robot) of `--duration` sim s. Between two sim times of its steady part it reads
from /proc the CPU of every process of the run (world, robot processes, markers, the launcher's measurement)
and, at the second, their resident memory. It prints and writes to docs/_bench_scale.md, with
docs/swarm_scale.png:
- start-up: wall s from the launch to sim time 0 (processes, nodes, discovery, every robot ready);
- the real-time factor between the two sim times;
- CPU s per sim s in all and per robot, and the world's share;
- RSS per robot (all processes' RSS / N);
- messages each robot published per sim s (result.json's messages_sent).

Configurations (--configs, each a label of CONFIGS): the pybullet world with the default packing (one process
per core past 12 robots), the same with the earlier default (12 processes), the kinematic world
(`--physics kinematic`) with the default packing, and the pybullet world free-running at 1x (`--free-running
--real-time-factor 1`: the world keeps its pace while the machine can, the robots tick on sim-time timers).
The figure also draws bench_hosts.py's rows (docs/_bench_hosts.json: the swarm across network-namespace hosts).

    python -m bench.bench_scale [--robots 10,20,50,100,200,500,1000] [--configs ...] [--duration 8] [--merge]

The rows also go to docs/_bench_scale.json; --merge keeps the rows there that this run does not measure
again (a sweep in parts). --before DIR runs every row a second time, right after, from another checkout (an
earlier commit with its own .venv, `make setup` there) as '<config>, before', and prints the ratios: before and
after side by side in one sweep.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, commit, cpu_seconds, emit, load_average, machine, rss_mb, wait_for_idle

# label: (extra swarm options, the largest count it is run at)
CONFIGS: dict[str, tuple[list[str], int]] = {
    "pybullet": ([], 500),
    "pybullet, 12 processes": (["--nodes-per-process", "{old}"], 200),
    "kinematic": (["--physics", "kinematic"], 1024),
    # free-running, paced at 1x: the world keeps its pace only while the machine can (robots on sim-time timers)
    "pybullet, free-running at 1x": (["--free-running", "--real-time-factor", "1"], 200),
}
HOSTS = ROOT / "docs" / "_bench_hosts.json"  # bench_hosts.py's rows, drawn in the figure as their own configurations
PROGRESS = re.compile(r"sim\s+([\d.]+) s \| rtf")


def run_one(n: int, extra: list[str], duration: float, window: tuple[float, float], out: Path,
            tree: Path = ROOT) -> dict:
    """One run of the swarm in checkout `tree` (its own .venv; this one by default); its figures, or {'error': ...}."""
    old = math.ceil(n / 12)  # the earlier default packing: at most 12 robot processes on 2 cores
    extra = [x.replace("{old}", str(old)) for x in extra]
    python = sys.executable if tree == ROOT else str(tree / ".venv" / "bin" / "python")
    cmd = [python, "-m", "collabots_ros.swarm", "--scenario", "large", "--robots", str(n), "--scale-arena",
           "--duration", str(duration), "--progress", "1", "--no-plots", "--out", str(out), *extra]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=tree, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    snaps: dict[float, tuple[dict, float, float]] = {}
    started = None
    tail: list[str] = []
    assert proc.stdout is not None
    for line in proc.stdout:
        tail = (tail + [line.rstrip()])[-20:]
        m = PROGRESS.search(line)
        if not m:
            continue
        t = float(m.group(1))
        if started is None:
            started = time.monotonic() - t0
        for mark in window:
            if mark not in snaps and t >= mark:
                pids = json.loads((out / "pids.json").read_text())
                pids["launcher"] = proc.pid
                snaps[mark] = ({k: cpu_seconds(v) for k, v in pids.items()}, t, time.monotonic())
                if mark == window[1]:
                    snaps[mark][0]["_rss"] = sum(rss_mb(v) or 0.0 for v in pids.values())
    proc.wait()
    if len(snaps) < 2:
        return {"error": f"exit {proc.returncode}: " + " / ".join(tail[-3:])}
    (a, ta, wa), (b, tb, wb) = snaps[window[0]], snaps[window[1]]
    sim = tb - ta
    cpu = {k: (b[k] - a[k]) / sim for k in a if not k.startswith("_") and a[k] is not None and b.get(k) is not None}
    res = json.loads((out / "result.json").read_text())
    sent = res.get("messages_sent") or {}
    per_robot_msgs = (sum(sent.values()) / n / res["sim_time"]) if sent and res.get("sim_time") else float("nan")
    return {"start_s": started, "rtf": sim / (wb - wa), "cpu": sum(cpu.values()), "world": cpu.get("world", 0.0),
            "robots_cpu": sum(v for k, v in cpu.items() if k.startswith("robot")),
            "processes": sum(1 for k in cpu if k.startswith("robot")), "rss_mb": b["_rss"] / n, "msgs": per_robot_msgs}


def write(rows: list[dict], args, path: str | None, png: str | None) -> None:
    lines = [
        "### Swarm size (bench/bench_scale.py)",
        "",
        f"Machine: {machine()}. *code*: the commit a row measured. `swarm --scenario large --robots N --scale-arena --duration "
        f"{args.duration:g}` in lockstep (the free-running rows: `--free-running --real-time-factor 1`, the world paced at 1x while the machine keeps up, "
        f"start-up there until the world's clock starts), the default scenario's density (3 m^2 per robot), markers and measurement on; "
        f"CPU and the real-time factor between sim {args.window[0]:g} and {args.window[1]:g} s; RSS at sim "
        f"{args.window[1]:g} s; *start-up* = wall s from the launch to sim time 0. Each row gives the 1-min load when it began (mostly the tail of the run before it: "
        f"a run of many processes keeps the load of 2 cores above 2 by itself). One run per row.",
        "",
        "| robots | config | robot processes | start-up wall s | real-time factor | CPU s per sim s | per robot | "
        "world | RSS MB per robot | messages per robot per sim s | load | code |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['n']} | {r['config']} | | | failed: {r['error'][:300]} | | | | | | {r['load']:.1f} | "
                         f"{r.get('commit', '')} |")
            continue
        lines.append(f"| {r['n']} | {r['config']} | {r['processes']} | {r['start_s']:.0f} | {r['rtf']:.2f}x | "
                     f"{r['cpu']:.2f} | {r['cpu'] / r['n']:.4f} | {r['world']:.2f} | {r['rss_mb']:.1f} | {r['msgs']:.1f} | "
                     f"{r['load']:.1f} | {r.get('commit', '')} |")
    emit(lines, path)
    if png:
        plot(rows, png)


def plot(rows: list[dict], png: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    for config in dict.fromkeys(r["config"] for r in rows):
        got = [r for r in rows if r["config"] == config and "error" not in r]
        if not got:
            continue
        ns = [r["n"] for r in got]
        for ax, key, f in ((axes[0], "rtf", lambda r: r["rtf"]), (axes[1], "cpu", lambda r: r["cpu"] / r["n"]),
                           (axes[2], "rss", lambda r: r["rss_mb"]), (axes[3], "start", lambda r: r["start_s"])):
            ax.plot(ns, [f(r) for r in got], "o-", label=config)
    hosts = json.loads(HOSTS.read_text()) if HOSTS.exists() else []
    for label in dict.fromkeys(f"{r['physics']}, {r['hosts']} robot hosts" for r in hosts if "error" not in r):
        got = sorted((r for r in hosts if "error" not in r and f"{r['physics']}, {r['hosts']} robot hosts" == label),
                     key=lambda r: r["n"])
        ns = [r["n"] for r in got]
        for ax, vals in ((axes[0], [r["rtf"] for r in got]), (axes[1], [r["cpu"] / r["n"] for r in got]),
                         (axes[2], [r["rss_mb"] / r["n"] for r in got]), (axes[3], [r["first_progress"] for r in got])):
            ax.plot(ns, vals, "s--", label=label + " (bench_hosts)")
    titles = ("real-time factor", "CPU s per robot per sim s", "RSS MB per robot", "start-up wall s")
    for ax, title in zip(axes, titles):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("robots")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].axhline(1.0, color="grey", lw=0.8)
    axes[0].legend(fontsize=8)
    fig.suptitle("whole swarm against its size (large, scaled to each count; lockstep unless named; 2 cores)")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="10,20,50,100,200,500,1000", help="robot counts [10,...,1000]")
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS), help=f"of: {', '.join(CONFIGS)} [all]")
    ap.add_argument("--duration", type=float, default=8.0, help="sim s per run [8]")
    ap.add_argument("--window", type=float, nargs=2, default=(3.0, 7.0), help="sim s the figures are taken between")
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_scale.md"))
    ap.add_argument("--png", default=str(ROOT / "docs" / "swarm_scale.png"))
    ap.add_argument("--merge", action="store_true", help="keep the earlier rows of docs/_bench_scale.json not re-measured")
    ap.add_argument("--render", action="store_true", help="only rewrite the table and the PNG from docs/_bench_scale.json")
    ap.add_argument("--before", metavar="DIR", help="a checkout of an earlier commit, set up (its .venv): each row "
                    "run there too, right after this tree's, as '<config>, before'; the ratios are printed")
    args = ap.parse_args()
    try:
        counts = [int(x) for x in args.robots.split(",") if x.strip()]
    except ValueError:
        sys.exit(f"bench_scale: --robots wants counts like 10,20,50 (got {args.robots!r})")
    unknown = [c for c in args.configs if c not in CONFIGS]
    if unknown or not counts or any(not 1 <= c <= 1024 for c in counts):
        sys.exit(f"bench_scale: --configs of {', '.join(CONFIGS)}; --robots in 1..1024 (got {args.configs}, {counts})")
    if not args.duration > args.window[1] > args.window[0] >= 0:
        sys.exit("bench_scale: need 0 <= window start < window end < duration")
    store = Path(args.write).with_suffix(".json")
    if args.render:
        if not store.exists():
            sys.exit(f"bench_scale: no {store} to render")
        write(json.loads(store.read_text()), args, args.write, args.png)
        return
    before = Path(args.before).resolve() if args.before else None
    if before and not (before / ".venv" / "bin" / "python").exists():
        sys.exit(f"bench_scale: --before {before}: no .venv there (run make setup in it)")
    wait_for_idle()
    kept: list[dict] = json.loads(store.read_text()) if args.merge and store.exists() else []
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            for config in args.configs:
                extra, most = CONFIGS[config]
                if n > most:
                    continue
                for tree, label in ((ROOT, config), *(((before, f"{config}, before"),) if before else ())):
                    load = load_average()
                    print(f"robots {n}, {label} (load {load:.1f}) ...", flush=True)
                    r = run_one(n, extra, args.duration, tuple(args.window),
                                Path(tmp) / f"{label}-{n}".replace(" ", "_").replace(",", ""), tree)
                    rows.append({"n": n, "config": label, "load": load, "commit": commit(tree), **r})
                    print(f"  {rows[-1]}", flush=True)
                    write(_merged(kept, rows), args, args.write, None)  # a stopped sweep keeps what it measured
                if before:
                    now, then = rows[-2], rows[-1]
                    if "error" not in now and "error" not in then:
                        print(f"  {n} robots, {config}: real-time factor {now['rtf']:.3f}x against {then['rtf']:.3f}x "
                              f"before ({now['rtf'] / then['rtf']:.2f}x); CPU s per sim s {now['cpu']:.2f} against "
                              f"{then['cpu']:.2f} ({now['cpu'] / then['cpu']:.2f}), the world's {now['world']:.2f} "
                              f"against {then['world']:.2f}", flush=True)
    every = _merged(kept, rows)
    atomic_json(store, every)
    write(every, args, args.write, args.png)


def _merged(kept: list[dict], rows: list[dict]) -> list[dict]:
    new = {(r["n"], r["config"]) for r in rows}
    order = list(CONFIGS)
    out = [r for r in kept if (r["n"], r["config"]) not in new] + rows
    return sorted(out, key=lambda r: (r["n"], order.index(r["config"]) if r["config"] in order else 99))


def atomic_json(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(rows, indent=1) + "\n")
    tmp.replace(path)


if __name__ == "__main__":
    main()
