"""Benchmark: a large swarm across hosts. One world host and H robot hosts (network namespaces on a bridge,
collabots_ros/netns.py), one discovery server, lockstep; heard sets judged against the ground truth.

The world host runs `swarm --world-only` with the discovery server it starts and `--record` of
/world/ground_truth only; robot host k runs `swarm --robots-only --ids ...` for its share of the robots (the
default packing: one process per core). Every part has the same `--scenario large --robots N --scale-arena`
(the default scenario's density). For each host it measures:
- start-up: wall s from the host's launch to its first progress line at sim time 0 (its processes started,
  its nodes made, discovery through the server, every robot ready);
- CPU s per sim s and RSS between two sim times of the steady part (from /proc: the namespaces share the
  machine's process table);
- per robot, from each robot's closing summary: swarm messages received (delivered + out of range +
  rejected, i.e. what DDS handed the process for it) and delivered (within comm_range), per sim s.
Heard sets are judged as bench_neighbours.py does (collabots_ros/metrics/heard.py): a robot must have heard
every sender within comm_range - tol in some ground-truth sample and no sender never within comm_range + tol.

    sudo .venv/bin/python -m bench.bench_hosts [--robots 1000] [--hosts 4] [--physics kinematic] [--duration 4]

Needs root (network namespaces). Writes docs/_bench_hosts.md and docs/_bench_hosts.json (--merge keeps the
rows there that this run does not measure again); exits 1 when a case fails or is not exact.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench.bench_neighbours import read_bag
from bench.common import ROOT, commit, cpu_seconds, emit, load_average, machine, rss_mb, wait_for_idle
from collabots_ros.metrics.heard import judge, pair_bounds, tolerance, wrong_pairs

PROGRESS = re.compile(r"sim\s+([\d.]+) s \| rtf")
# a robot's closing summary: id, delivered, out of range, rejected, heard
UP = re.compile(r"\[INFO\] \[([\d.]+)\] \[robot_(\d+)\.robot\]: robot \d+ up:")
READY = re.compile(r"\[robot_(\d+)\.robot\]: lockstep: ready ([\d.]+) wall s after it was made")
SUMMARY = re.compile(r"robot (\d+): delivered (\d+), out of range (\d+),.*? rejected (\d+) .*? heard \[([\d, ]*)\]")
PORT = 11811
NOT_RECORDED = ["/robot_*", "/swarm/*", "/clock", "/world/markers*", "/rosout", "/parameter_events"]


class Host:
    """One part of the run in its namespace: its launcher, its output lines, the sim times it reached."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], out: Path, window: tuple[float, float]):
        self.name, self.out, self.window = name, out, window
        self.t0, self.epoch = time.monotonic(), time.time()
        self.proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        self.started: float | None = None
        self.snaps: dict[float, tuple[dict, float, float]] = {}
        self.tail: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        self.out.mkdir(parents=True, exist_ok=True)
        with open(self.out.parent / f"{self.name}.out", "w") as keep:  # the launcher's own lines, whole
            for line in self.proc.stdout:
                keep.write(line)
                keep.flush()
                self._line(line)

    def _line(self, line: str) -> None:
        self.tail = (self.tail + [line.rstrip()])[-30:]
        m = PROGRESS.search(line)
        if not m:
            return
        t = float(m.group(1))
        if self.started is None:
            self.started = time.monotonic() - self.t0
        for mark in self.window:
            if mark not in self.snaps and t >= mark:
                self.snaps[mark] = (self._measure(mark == self.window[1]), t, time.monotonic())

    def _measure(self, with_rss: bool) -> dict:
        try:
            pids = json.loads((self.out / "pids.json").read_text())
        except (OSError, ValueError):
            pids = {}
        pids["launcher"] = self.proc.pid
        got = {k: cpu_seconds(v) for k, v in pids.items()}
        if with_rss:
            got["_rss"] = sum(rss_mb(v) or 0.0 for v in pids.values())
        return got

    def figures(self) -> dict:
        if len(self.snaps) < 2:
            return {"error": f"exit {self.proc.returncode}: " + " / ".join(self.tail[-4:])}
        (a, ta, wa), (b, tb, wb) = self.snaps[self.window[0]], self.snaps[self.window[1]]
        cpu = {k: (b[k] - a[k]) / (tb - ta) for k in a
               if not k.startswith("_") and a[k] is not None and b.get(k) is not None}
        return {"start_s": self.started, "rtf": (tb - ta) / (wb - wa), "cpu": sum(cpu.values()),
                "processes": sum(1 for k in cpu if k.startswith("robot")), "rss_mb": b["_rss"]}

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.reader.join(timeout=5)


def shares(n: int, hosts: int) -> list[tuple[int, int]]:
    """Robot ids [a, b] per host, as even as can be."""
    edges = [round(k * n / hosts) for k in range(hosts + 1)]
    return [(edges[k], edges[k + 1] - 1) for k in range(hosts)]


def robot_summaries(out: Path, epoch: float) -> dict[int, dict]:
    """Per robot of one host, from its log: received, delivered, heard (its closing summary), made (wall s from
    the host's launch to its node's "up") and discovery (wall s from then to its lockstep READY)."""
    got: dict[int, dict] = {}
    for log in (out / "logs").glob("robot*.log"):
        text = log.read_text(errors="replace")
        for rid, dlv, oor, rej, ids in SUMMARY.findall(text):
            got.setdefault(int(rid), {}).update(received=int(dlv) + int(oor) + int(rej), delivered=int(dlv),
                                                heard={int(i) for i in ids.replace(" ", "").split(",") if i})
        for stamp, rid in UP.findall(text):
            got.setdefault(int(rid), {})["made"] = float(stamp) - epoch
        for rid, s in READY.findall(text):
            got.setdefault(int(rid), {})["discovery"] = float(s)
    return {r: v for r, v in got.items() if "heard" in v}


def run_case(n: int, hosts: int, physics: str, a, tmp: Path) -> dict:
    from collabots_ros.netns import TestNet
    robot_hosts = [f"robots{k}" for k in range(hosts)]
    domain = 40 + (os.getpid() % 50)
    row: dict = {"n": n, "hosts": hosts, "physics": physics, "duration": a.duration, "load": load_average(),
                 "commit": commit()}
    common = ["--scenario", "large", "--robots", str(n), "--scale-arena", "--seed", str(a.seed),
              "--duration", str(a.duration), "--progress", "1", "--no-plots", "--network", "--domain-id", str(domain),
              "--physics", physics]
    with TestNet(["world", *robot_hosts]) as net:
        server = f"{net.addr['world']}:{PORT}"
        base = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        bag = tmp / "truth.mcap"
        parts: list[Host] = []
        try:
            world_out = tmp / "world"
            parts.append(Host("world", net.cmd("world", [
                sys.executable, "-m", "collabots_ros.swarm", *common, "--out", str(world_out), "--world-only",
                "--discovery-server", f"start={server}", "--no-markers", "--record", str(bag),
                *(x for pat in NOT_RECORDED for x in ("--record-exclude", pat))]), base, world_out, a.window))
            for h, (lo, hi) in zip(robot_hosts, shares(n, hosts)):
                out = tmp / h
                parts.append(Host(h, net.cmd(h, [
                    sys.executable, "-m", "collabots_ros.swarm", *common, "--out", str(out), "--robots-only",
                    "--ids", f"{lo}-{hi}", "--discovery-server", server, "--world-timeout", str(a.world_timeout)]),
                    base, out, a.window))
            deadline = time.monotonic() + a.timeout
            while time.monotonic() < deadline and any(p.proc.poll() is None for p in parts):
                if parts[0].proc.poll() is not None or any(p.proc.poll() not in (None, 0) for p in parts):
                    # the world is done (its robot hosts stop once its clock has been silent a while) or a part failed
                    deadline = min(deadline, time.monotonic() + a.world_timeout + 30.0)
                time.sleep(1.0)
        finally:
            for p in parts:
                p.stop()
    row["parts"] = {p.name: dict(p.figures(), rc=p.proc.returncode) for p in parts}
    failed = [f"{k}: {v['error']}" for k, v in row["parts"].items() if "error" in v]
    failed += [f"{k}: exit {v['rc']}" for k, v in row["parts"].items() if "error" not in v and v["rc"] != 0]
    robots: dict[int, dict] = {}
    for h, p in zip(robot_hosts, parts[1:]):
        got = robot_summaries(tmp / h, p.epoch)
        row["parts"][h]["robots"] = len(got)
        robots.update(got)
    if len(robots) < n:
        failed.append(f"{len(robots)} of {n} robots summarised")
    if not bag.exists():
        failed.append("no ground-truth bag")
    if failed:
        row["error"] = "; ".join(failed)[:600]
        return row
    res = json.loads((tmp / "world" / "result.json").read_text())
    sim = float(res["sim_time"])
    for h, (lo, hi) in zip(robot_hosts, shares(n, hosts)):
        got = [robots[i] for i in range(lo, hi + 1)]
        for key in ("received", "delivered"):
            row["parts"][h][key] = statistics.median(r[key] for r in got) / sim
        for key in ("made", "discovery"):
            vals = [r[key] for r in got if key in r]
            row["parts"][h][key] = (statistics.median(vals), max(vals)) if vals else None
    row["robots"] = {i: {k: v for k, v in r.items() if k != "heard"} for i, r in sorted(robots.items())}
    samples = read_bag(bag)
    tol = tolerance(a.max_speed, a.odom_noise, a.truth_rate, a.lag)
    must, may = pair_bounds(samples, a.comm_range, tol)
    verdict = judge({i: r["heard"] for i, r in robots.items()}, must, may)
    rec = [r["received"] / sim for r in robots.values()]
    dlv = [r["delivered"] / sim for r in robots.values()]
    row.update(sim=sim, samples=len(samples), tol=tol, received=statistics.median(rec), delivered=statistics.median(dlv),
               received_range=(min(rec), max(rec)), delivered_range=(min(dlv), max(dlv)),
               must_pairs=verdict["must_pairs"], heard_pairs=verdict["heard_pairs"], band_pairs=verdict["band_pairs"],
               missed=verdict["missed"], extra=verdict["extra"],
               first_progress=max(p["start_s"] for p in row["parts"].values()),
               cpu=sum(p["cpu"] for p in row["parts"].values()), rss_mb=sum(p["rss_mb"] for p in row["parts"].values()),
               rtf=row["parts"]["world"]["rtf"])
    return row


def write(rows: list[dict], path: str | None) -> None:
    lines = [
        "### A swarm across hosts (bench/bench_hosts.py)",
        "",
        f"Machine: {machine()}; every host is a network namespace on it (one bridge, the same 2 cores). *code*: the "
        "commit a row measured. One world host (`--world-only`, the discovery server it starts, `--record` of the "
        "ground truth) and H robot hosts (`--robots-only --ids ...`, default packing), `--scenario large --robots N "
        "--scale-arena`, lockstep, UDP between namespaces. *start-up*: wall s from a host's launch to its sim time 0 "
        "(the last host's for the run); CPU and the real-time factor between two sim times of the steady part; "
        "*received*: swarm messages DDS handed a robot's process for it per sim s (delivered + out of range + "
        "rejected), *delivered*: those within comm_range (median robot, range in brackets). Exact: no robot missed a "
        "sender within comm_range - tol and none heard one never within comm_range + tol (bench_neighbours' judgement).",
        "",
        "| robots | hosts | physics | sim s | start-up wall s | real-time factor | CPU s per sim s | per robot | RSS MB "
        "per robot | received /robot/sim s | delivered /robot/sim s | must / heard / band pairs | missed | extra | exact "
        "| load | code |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['n']} | {r['hosts']} | {r['physics']} | | | failed: {r['error'][:300]} | | | | | | | | | "
                         f"| {r['load']:.1f} | {r.get('commit', '')} |")
            continue
        missed, extra = wrong_pairs(r)
        lines.append(
            f"| {r['n']} | {r['hosts']} | {r['physics']} | {r['sim']:.1f} | {r['first_progress']:.0f} | {r['rtf']:.3f}x | "
            f"{r['cpu']:.1f} | {r['cpu'] / r['n']:.4f} | {r['rss_mb'] / r['n']:.1f} | {r['received']:.0f} "
            f"({r['received_range'][0]:.0f}-{r['received_range'][1]:.0f}) | {r['delivered']:.1f} "
            f"({r['delivered_range'][0]:.1f}-{r['delivered_range'][1]:.1f}) | {r['must_pairs']} / {r['heard_pairs']} / "
            f"{r['band_pairs']} | {missed} | {extra} | {'yes' if not missed and not extra else 'no'} | {r['load']:.1f} | "
            f"{r['commit']} |")
    lines += ["", "Per host (the same runs):", "",
              "| robots | host | robots there | robot processes | start-up wall s | nodes made, wall s (median / last) "
              "| discovery wall s per robot (median / max) | CPU s per sim s | per robot | RSS MB | per robot | "
              "received /robot/sim s | delivered /robot/sim s |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for name, p in r.get("parts", {}).items():
            if "error" in p:
                continue
            k = p.get("robots") or 0
            pair = lambda v: f"{v[0]:.1f} / {v[1]:.1f}" if v else ""  # noqa: E731
            cpu_each, rss_each = (f"{p['cpu'] / k:.4f}", f"{p['rss_mb'] / k:.1f}") if k else ("", "")
            lines.append(f"| {r['n']} | {name} | {k or ''} | {p['processes']} | {p['start_s']:.0f} | "
                         f"{pair(p.get('made'))} | {pair(p.get('discovery'))} | {p['cpu']:.2f} | "
                         f"{cpu_each} | {p['rss_mb']:.0f} | {rss_each} | "
                         + (f"{p['received']:.0f} | {p['delivered']:.1f} |" if "received" in p else " | |"))
    emit(lines, path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", default="1000", help="comma-separated robot counts [1000]")
    ap.add_argument("--hosts", type=int, default=4, help="robot hosts (plus the world's) [4]")
    ap.add_argument("--physics", default="kinematic", choices=["kinematic", "pybullet"])
    ap.add_argument("--duration", type=float, default=4.0, help="sim s per run [4]")
    ap.add_argument("--window", type=float, nargs=2, default=(1.0, 3.0), help="sim s of the CPU window [1 3]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lag", type=float, default=0.3, help="as bench_neighbours' [0.3]")
    ap.add_argument("--timeout", type=float, default=3600.0, help="wall s per run before it is stopped [3600]")
    ap.add_argument("--world-timeout", type=float, default=120.0,
                    help="the robot hosts' --world-timeout (a large world takes long to start) [120]")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_hosts.md"))
    ap.add_argument("--keep", action="store_true", help="keep each run's directory (a failed run's is kept)")
    ap.add_argument("--merge", action="store_true", help="keep the rows of docs/_bench_hosts.json not run again")
    ap.add_argument("--render", action="store_true", help="only rewrite the table from docs/_bench_hosts.json")
    a = ap.parse_args()
    if a.render:
        js = Path(a.out).with_suffix(".json")
        if not js.exists():
            ap.error(f"no {js} to render")
        write(json.loads(js.read_text()), a.out)
        return 0
    try:
        counts = [int(x) for x in a.robots.split(",")]
    except ValueError:
        ap.error(f"--robots takes counts like 200,1000 (got {a.robots!r})")
    if any(c < a.hosts for c in counts) or a.hosts < 1 or a.duration <= a.window[1] or a.window[0] >= a.window[1]:
        ap.error("need robots >= hosts >= 1 and window start < window end < duration")
    if os.geteuid() != 0:
        ap.error("network namespaces need root")
    import yaml
    robot = yaml.safe_load((ROOT / "config" / "robot.yaml").read_text())["/**"]["ros__parameters"]
    world = next(iter(yaml.safe_load((ROOT / "config" / "world.yaml").read_text()).values()))["ros__parameters"]
    a.comm_range, a.max_speed = float(robot["comm_range"]), float(robot["max_speed"])
    a.odom_noise, a.truth_rate = float(world["odom_noise"]), float(world["ground_truth_rate"])
    js = Path(a.out).with_suffix(".json")
    kept = json.loads(js.read_text()) if a.merge and js.exists() else []
    rows: list[dict] = []
    for n in counts:
        wait_for_idle()
        print(f"{n} robots on {a.hosts} robot hosts, {a.physics} ...", flush=True)
        tmp = tempfile.mkdtemp(prefix="bench-hosts-")
        row = run_case(n, a.hosts, a.physics, a, Path(tmp))
        if a.keep or "error" in row:
            print(f"   its logs: {tmp}", flush=True)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
        rows.append(row)
        print(f"   {row.get('error') or 'rtf %.3f, start-up %.0f s, missed %d, extra %d' % (row['rtf'], row['first_progress'], *wrong_pairs(row))}",
              flush=True)
    key = {(r["n"], r["hosts"], r["physics"]) for r in rows}
    allrows = [r for r in kept if (r["n"], r["hosts"], r["physics"]) not in key] + rows
    allrows.sort(key=lambda r: (r["n"], r["hosts"], r["physics"]))
    js.write_text(json.dumps(allrows, indent=1, default=lambda o: sorted(o) if isinstance(o, set) else str(o)))
    write(allrows, a.out)
    return 0 if all("error" not in r and not r["missed"] and not r["extra"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
