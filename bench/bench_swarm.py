"""Swarm scaling benchmark: the world and N robots at 10 Hz control, as fast as the machine allows.

Two configurations side by side for each (N, nodes per process):
- before: DDS content filters on sender position and /clock at every world tick (60 Hz), as until now;
- after:  the defaults (sender position read from each raw sample, /clock at 10 Hz, inputs polled at the tick);
- events: the defaults but poll_inputs false: every swarm message and sensor reading wakes the executor;
- broadcast: the defaults with comm_range 100 m (beyond the arena): every robot takes every swarm message,
  the baseline that neighbour-limited delivery must not cost more than.
For each run: achieved real-time factor, CPU per robot node and per sim second (its process's CPU divided by
the nodes it holds), world CPU per robot per sim second, and per robot per sim second the swarm messages
delivered within comm_range (median). Constant density: the arena grows with N. Writes a table to
docs/_bench_swarm.md and the figure docs/swarm_scaling.png.

    .venv/bin/python -m bench.bench_swarm                        # N = 10 20 40 80 processes, 40 and 200 nodes packed
    .venv/bin/python -m bench.bench_swarm --robots 10 20 --packed 40 --duration 10 --configs after
    .venv/bin/python -m bench.bench_swarm --resume --duration 10   # run only what bench/data/swarm_runs.json lacks
A run still going after --wall-limit wall s (900) is stopped as Ctrl-C stops it and its row says so.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench.common import ROOT, cpu_seconds, machine

# the configurations compared: robot parameters and world parameter overrides
CONFIGS = {"before": (["content_filter:=true"], {"clock_rate": 1000.0}),  # /clock capped at the tick: every tick
           "after": ([], {}),
           # the defaults, free-running (robots on sim-time timers; lockstep is the default)
           "free": ([], {}),
           # the same, but every swarm message and sensor reading wakes the executor (as before poll_inputs)
           "events": (["poll_inputs:=false"], {}),
           # no neighbour limit: comm_range beyond the arena, so every robot takes every swarm message
           "broadcast": (["comm_range:=100.0"], {})}
PACKED_K = 20  # robot nodes per process in the packed runs (--packed N)
FREE_RUNNING = {"before", "events", "free"}  # the configurations run free-running; the others in lockstep


def scenario_for(n: int, path: Path) -> Path:
    side = round(1.6 * math.sqrt(n) + 1.0, 2)  # about 2.6 m^2 per robot: constant density
    path.write_text(f"""name: bench{n}
seed: 1
arena: {{width: {side}, height: {side}}}
terrain: {{roughness: 0.003, resolution: 32, obstacles: [], difficult_zones: []}}
targets:
  - {{center: [{side - 0.6}, {side - 0.6}], radius: 0.3}}
robots:
  count: {n}
  start: {{center: [{side / 2}, {side / 2}], radius: {side * 0.42}}}
""")
    return path


def world_params(overrides: dict, path: Path) -> Path:
    """config/world.yaml with some values replaced (the launcher takes a whole params file for the world)."""
    text = (ROOT / "config" / "world.yaml").read_text()
    for k, v in overrides.items():
        text, n = re.subn(rf"^(\s*{k}:).*$", rf"\g<1> {v}", text, flags=re.MULTILINE)
        if n != 1:
            raise SystemExit(f"bench_swarm: {k} not found in config/world.yaml")
    path.write_text(text)
    return path


def udp_overflows() -> int:
    """The kernel's count of UDP datagrams dropped for a full socket receive buffer (all sockets)."""
    rows = [ln.split() for ln in Path("/proc/net/snmp").read_text().splitlines() if ln.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def nodes_in(name: str) -> int:
    """robot_3 -> 1; robots_0-19 -> 20 (the launcher's child names)."""
    m = re.fullmatch(r"robots_(\d+)-(\d+)", name)
    return int(m.group(2)) - int(m.group(1)) + 1 if m else 1


def run(n: int, k: int, config: str, duration: float, rtf: float, tmp: Path, wall_limit: float = 3600.0, python: str = sys.executable) -> dict:
    """One swarm run; `python` is the interpreter whose collabots_ros is run (another checkout's venv)."""
    robot_params, world_over = CONFIGS[config]
    out = tmp / f"n{n}_k{k}_{config}"
    cmd = [python, "-m", "collabots_ros.swarm", "--scenario", str(scenario_for(n, tmp / f"bench{n}.yaml")),
           "--duration", str(duration), "--real-time-factor", str(rtf), "--out", str(out), "--progress", "5",
           "--stagger", "0.1", "--nodes-per-process", str(k), "--no-markers",
           "--world-params-file", str(world_params(world_over, tmp / f"world_{config}.yaml"))]
    for p in robot_params:
        cmd += ["--robot-param", p]
    if config in FREE_RUNNING:  # content filters and a callback per sample are free-running's (docs/lockstep.md)
        cmd.append("--free-running")
    cpu: dict[str, float] = {}
    base: dict[str, float] = {}  # CPU when the world started its clock: start-up (imports, discovery) excluded
    done = threading.Event()
    world_log = out / "logs" / "world.log"

    def sample():
        while not done.is_set():
            if (out / "pids.json").exists():
                for name, pid in json.loads((out / "pids.json").read_text()).items():
                    c = cpu_seconds(pid)
                    if c is not None:
                        cpu[name] = c
                if not base and world_log.exists() and "starting the clock" in world_log.read_text(errors="replace"):
                    base.update(cpu)
            time.sleep(0.25)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    t0, drops0 = time.monotonic(), udp_overflows()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
    limited = False
    try:
        stdout, _ = proc.communicate(timeout=wall_limit)
    except subprocess.TimeoutExpired:
        # past the wall limit: stopped as Ctrl-C stops it (its children go, result.json says how far it got)
        limited = True
        proc.send_signal(signal.SIGINT)
        try:
            stdout, _ = proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, _ = proc.communicate()
    wall, drops = time.monotonic() - t0, udp_overflows() - drops0
    done.set()
    th.join()
    rtf = [float(m) for m in re.findall(r"rtf\s+([\d.]+)", stdout)[1:]]  # the first line is the start
    res = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    sim = res.get("sim_time")
    if not sim and world_log.exists():  # stopped before the launcher wrote its result: the world's last report
        reached = re.findall(r"sim\s+([\d.]+) s", world_log.read_text(errors="replace"))
        sim = float(reached[-1]) if reached else None
    sim = sim or duration
    delivered = []
    for log in (out / "logs").glob("robot*.log"):
        delivered += [int(d) / sim for d in re.findall(r"robot \d+: delivered (\d+)", log.read_text(errors="replace"))]
    cpu = {name: v - base.get(name, 0.0) for name, v in cpu.items()}
    per_node = [v / nodes_in(name) / sim for name, v in cpu.items() if name.startswith("robot")]
    return {"n": n, "k": k, "config": config, "wall": wall, "sim": sim,
            "rtf": statistics.median(rtf) if rtf else math.nan,
            "cpu_node": statistics.median(per_node) if per_node else math.nan,
            "world_cpu_robot": cpu.get("world", math.nan) / sim / n,
            "delivered": statistics.median(delivered) if delivered else math.nan,
            "reports": len(delivered), "rc": proc.returncode, "load": os.getloadavg()[0], "udp_drops": drops,
            "limited": limited}


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    for config, style in (("before", "o--"), ("after", "s-"), ("events", "x-."), ("broadcast", "^:")):
        for k, colour in zip(sorted({r["k"] for r in rows}), colours * 4):
            sel = sorted((r for r in rows if r["config"] == config and r["k"] == k and not r.get("limited")),
                         key=lambda r: r["n"])
            if not sel:
                continue
            label = f"{config}, {f'{k} nodes per process' if k > 1 else 'one process per robot'}"
            a.plot([r["n"] for r in sel], [r["cpu_node"] for r in sel], style, color=colour, label=label)
            b.plot([r["n"] for r in sel], [r["rtf"] for r in sel], style, color=colour, label=label)
    a.set(xlabel="robots", ylabel="CPU s per robot per sim s", xscale="log", title="CPU per robot node")
    b.set(xlabel="robots", ylabel="achieved real-time factor", xscale="log", yscale="log", title="real-time factor")
    b.axhline(1.0, color="grey", lw=0.8)
    a.legend(fontsize=7)
    fig.suptitle(f"bench/bench_swarm.py, {os.cpu_count()} cores, load {statistics.median(r['load'] for r in rows):.0f}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write(rows: list[dict], runs: list[tuple[int, int]], load0: tuple[float, float, float], a) -> str:
    load1 = os.getloadavg()
    lines = ["## Swarm scaling (bench/bench_swarm.py)", "",
             (f"Machine: {machine()}. Load average (1, 5, 15 min) {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f} at the "
             f"start, {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} at the end; each row gives the 1-min load when it "
             f"ended. World + N robots, 10 Hz control, real_time_factor {a.real_time_factor:g} (0: as fast as possible), "
             f"{a.duration:g} sim s "
             "per run, constant density (~2.6 m² per robot). before = DDS content filters and /clock at every tick "
             "(60 Hz); after = the defaults (sender position read from each raw sample, /clock at 10 Hz, inputs taken at "
             "the control tick); events = after with poll_inputs false (every sample wakes the executor); broadcast = "
             "after with comm_range 100 m (every robot takes every message). CPU = "
             "user+system s per sim s once the clock runs: per robot node (its process's CPU / its nodes, median), the world's per robot. "
             "Delivered = swarm messages per robot per sim s within comm_range (median). UDP drops = datagrams the kernel "
             "dropped for a full socket receive buffer during the run (start-up included). A run still going after "
             f"{a.wall_limit:g} wall s was stopped: its row says how far it got."), "",
             ("| robots | nodes/process | config | achieved RTF | CPU per robot [s/sim s] | world CPU per robot [s/sim s] "
              "| delivered /robot/s | UDP drops | load |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["k"] > 1, r["n"], r["k"], list(CONFIGS).index(r["config"]))):
        if r.get("limited"):  # its per-sim-second figures divide by the little sim time it reached: not shown
            lines.append(f"| {r['n']} | {r['k']} | {r['config']}: stopped after {r['wall']:.0f} wall s at sim "
                         f"{r['sim']:.1f} s | — | — | — | — | {r.get('udp_drops', 0)} | {r['load']:.0f} |")
            continue
        lines.append(f"| {r['n']} | {r['k']} | {r['config']} | {r['rtf']:.2f} | {r['cpu_node']:.3f} | "
                     f"{r['world_cpu_robot']:.4f} | {r['delivered']:.1f} | {r.get('udp_drops', 0)} | {r['load']:.0f} |")
    lines.append("")
    for n, k in runs:
        pair = {r["config"]: r for r in rows if r["n"] == n and r["k"] == k}
        f = pair.get("after")
        for base in ("before", "events", "broadcast"):
            b = pair.get(base)
            if (f and b and not f.get("limited") and not b.get("limited")
                    and b["cpu_node"] > 0 and b["rtf"] > 0 and b["delivered"] > 0):
                lines.append(f"- N={n}, {k} per process: after / {base} = CPU per robot {f['cpu_node'] / b['cpu_node']:.2f}, "
                             f"world CPU {f['world_cpu_robot'] / max(b['world_cpu_robot'], 1e-9):.2f}, "
                             f"RTF {f['rtf'] / b['rtf']:.2f}, delivered {f['delivered'] / b['delivered']:.2f}")
    lines.append(f"- Figure: [swarm_scaling.png]({Path(a.png).name}).")
    Path(a.out).write_text("\n".join(lines) + "\n")
    if rows:
        figure(rows, Path(a.png))
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, nargs="*", default=[10, 20, 40, 80], help="one process per robot")
    ap.add_argument("--packed", type=int, nargs="*", default=[40, 200], help="robots in the packed runs")
    ap.add_argument("--packed-k", type=int, nargs="+", default=[PACKED_K],
                    help=f"robot nodes per process in the packed runs [{PACKED_K}]")
    ap.add_argument("--real-time-factor", type=float, default=0.0,
                    help="the world's pace (0: as fast as it can go) [0]")
    ap.add_argument("--duration", type=float, default=20.0, help="sim s per run")
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_swarm.md"))
    ap.add_argument("--png", default=str(ROOT / "docs" / "swarm_scaling.png"))
    ap.add_argument("--wall-limit", type=float, default=900.0,
                    help="wall s a run may take; past it the run is stopped and its row marked [900]")
    ap.add_argument("--data", default=str(ROOT / "bench" / "data" / "swarm_runs.json"),
                    help="every run's row, rewritten after each run (JSON)")
    ap.add_argument("--resume", action="store_true",
                    help="keep the rows in --data and run only the (N, K, config) they lack")
    a = ap.parse_args()
    load0 = os.getloadavg()
    data = Path(a.data)
    if a.real_time_factor < 0 or min(a.packed_k) < 1:
        ap.error("--real-time-factor must be >= 0 and --packed-k >= 1")
    runs = [(n, 1) for n in a.robots] + [(n, k) for n in a.packed for k in a.packed_k]
    rows = []
    if a.resume and data.is_file():
        saved = json.loads(data.read_text())
        rows, load0 = saved["rows"], tuple(saved["load0"])
        print(f"resuming: {len(rows)} rows from {data}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-swarm-") as tmp:
        for n, k in runs:
            for config in a.configs:  # side by side: both configurations of one (N, K) in turn
                if any((r["n"], r["k"], r["config"]) == (n, k, config) for r in rows):
                    continue
                print(f"N={n} K={k} {config} ...", flush=True)
                row = run(n, k, config, a.duration, a.real_time_factor, Path(tmp), a.wall_limit)
                print(f"   rtf {row['rtf']:.2f}, cpu/robot {row['cpu_node']:.3f}, world cpu/robot "
                      f"{row['world_cpu_robot']:.4f} s per sim s, delivered {row['delivered']:.1f}/s "
                      f"({row['reports']} robots reported, exit {row['rc']}, wall {row['wall']:.0f} s, UDP drops {row['udp_drops']}, "
                      f"load {row['load']:.1f})", flush=True)
                rows.append(row)
                data.parent.mkdir(parents=True, exist_ok=True)
                data.write_text(json.dumps({"load0": list(load0), "machine": machine(), "rows": rows}, indent=1) + "\n")
                write(rows, runs, load0, a)  # after every run: a long sweep stopped early still leaves its table
    print(write(rows, runs, load0, a))
    return 0


if __name__ == "__main__":
    sys.exit(main())
