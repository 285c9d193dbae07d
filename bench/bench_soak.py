"""Soak: a swarm run for many sim minutes; does any process grow, is any reliable message lost?

One launcher run (`swarm`, real processes, one robot node per process, default scenario with --robots N)
for --duration sim s. While it runs, this script
- samples each robot process's and the world's resident set (VmRSS from /proc) with the sim time (from the
  world's once-a-second status line), and
- listens on /swarm/chirp itself, RELIABLE and KEEP_ALL, with no range filter: every robot's own
  come-hither calls (hops 0) carry its sequence number, one more per call, so a number missing between the
  first and the last one heard from that robot is a reliable message that did not arrive. (Relayed copies
  carry the origin's number, not a sequence of their own: they are counted, not checked.)

RSS growth is taken from the first sample after --warmup sim s (imports, discovery and the first map
allocations done) to the last sample before the run ends. Writes docs/_bench_soak.md and
docs/img/soak_rss.png.

    .venv/bin/python -m bench.bench_soak                      # 20 robots, 600 sim s, real time asked
    .venv/bin/python -m bench.bench_soak --robots 40 --duration 600
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench.common import ROOT, machine, rss_mb
from collabots_ros.processes import DomainLease, apply_dds_env, isolated_env

STATUS = re.compile(r"\[world\]: sim\s+([\d.]+) s\s+real-time factor\s+([\d.]+)\s+robots active (\d+)/(\d+)")


def last_status(log: Path) -> tuple[float, float, int, int] | None:
    """(sim s, real-time factor, robots active, robots) of the world's newest status line."""
    try:
        with log.open("rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - 4096))
            tail = fh.read().decode(errors="replace")
    except OSError:
        return None
    found = STATUS.findall(tail)
    if not found:
        return None
    s, r, act, n = found[-1]
    return float(s), float(r), int(act), int(n)


class ChirpListener:
    """An rclpy node in this process that hears every chirp reliably (KEEP_ALL), in its own thread."""

    def __init__(self, env: dict[str, str]):
        apply_dds_env(env)
        import rclpy
        from collabots_msgs.msg import Chirp
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("soak_listener", context=self.ctx)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.own: dict[int, set[int]] = {}  # origin id -> its own calls' sequence numbers heard
        self.relayed = 0
        self.lock = threading.Lock()
        self.node.create_subscription(Chirp, "/swarm/chirp", self._on_chirp, qos)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while self.ctx.ok():
                self.ex.spin_once(timeout_sec=0.2)
        except Exception:  # the context shut down under the wait
            pass

    def _on_chirp(self, msg) -> None:
        with self.lock:
            if msg.hops == 0 and msg.sender_id == msg.origin_id:
                self.own.setdefault(int(msg.origin_id), set()).add(int(msg.seq))
            else:
                self.relayed += 1

    def close(self) -> None:
        self.ctx.try_shutdown()
        self.thread.join(timeout=5)
        self.ex.shutdown()

    def losses(self) -> dict[int, tuple[int, int]]:
        """origin -> (calls heard, calls missing between its first and last heard)."""
        with self.lock:
            return {o: (len(s), max(s) - min(s) + 1 - len(s)) for o, s in sorted(self.own.items())}


def figure(samples: dict[str, list[tuple[float, float]]], warmup: float, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, pts in sorted(samples.items()):
        if not pts:
            continue
        xs, ys = zip(*pts)
        ax.plot(xs, ys, lw=1.8 if name == "world" else 0.8, color="black" if name == "world" else None,
                alpha=1.0 if name == "world" else 0.6, label="world" if name == "world" else None)
    ax.axvline(warmup, color="grey", ls="--", lw=0.8)
    ax.text(warmup, ax.get_ylim()[1], " baseline", va="top", fontsize=8, color="grey")
    ax.set_xlabel("sim time [s]")
    ax.set_ylabel("resident set [MB]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=20, help="robot processes [20]")
    ap.add_argument("--duration", type=float, default=600.0, help="sim s [600]")
    ap.add_argument("--real-time-factor", type=float, default=1.0, help="world speed asked [1.0]")
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--warmup", type=float, default=60.0, help="sim s before the RSS baseline [60]")
    ap.add_argument("--every", type=float, default=5.0, help="wall s between RSS samples [5]")
    ap.add_argument("--doc", default=str(ROOT / "docs" / "_bench_soak.md"))
    ap.add_argument("--png", default=str(ROOT / "docs" / "img" / "soak_rss.png"))
    a = ap.parse_args()
    if a.robots < 1 or a.duration <= a.warmup:
        print("bench_soak: need --robots >= 1 and --duration > --warmup", file=sys.stderr)
        return 2
    load0 = os.getloadavg()
    samples: dict[str, list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_soak_") as tmp_s, DomainLease() as lease:
        out = Path(tmp_s) / "run"
        env = isolated_env(lease.domain_id)
        listener = ChirpListener(env)
        cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", a.scenario, "--robots", str(a.robots),
               "--duration", str(a.duration), "--real-time-factor", str(a.real_time_factor),
               "--domain-id", str(lease.domain_id), "--nodes-per-process", "1", "--no-markers",
               "--out", str(out), "--progress", "30"]
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
        reader.start()
        world_log = out / "logs" / "world.log"
        last_print = 0.0
        try:
            while proc.poll() is None:
                time.sleep(a.every)
                st = last_status(world_log)
                if st is None or not (out / "pids.json").exists():
                    continue
                sim = st[0]
                pids = json.loads((out / "pids.json").read_text())
                for name, pid in pids.items():
                    if name.startswith("robot_") or name == "world":
                        r = rss_mb(pid)
                        if r is not None:
                            samples.setdefault(name, []).append((sim, r))
                if time.monotonic() - last_print > 60:
                    last_print = time.monotonic()
                    robots = [pts[-1][1] for n, pts in samples.items() if n != "world" and pts]
                    print(f"[soak] sim {sim:6.1f} s  rtf {st[1]:.2f}  active {st[2]}/{st[3]}  robot RSS median "
                          f"{statistics.median(robots) if robots else 0:.1f} MB  own chirps heard "
                          f"{sum(h for h, _ in listener.losses().values())}  load {os.getloadavg()[0]:.1f}",
                          flush=True)
        except KeyboardInterrupt:
            proc.terminate()
        rc = proc.wait()
        wall = time.monotonic() - t0
        reader.join(timeout=5)
        time.sleep(1.0)
        losses = listener.losses()
        relayed = listener.relayed
        listener.close()
        result = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    load1 = os.getloadavg()
    sim_end = max((p[-1][0] for p in samples.values() if p), default=0.0)
    growth = {}
    for name, pts in samples.items():
        base = next((r for s, r in pts if s >= a.warmup), None)
        if base is None or not pts:
            continue
        growth[name] = (base, pts[-1][1], 100.0 * (pts[-1][1] - base) / base)
    robots = {n: g for n, g in growth.items() if n != "world"}
    heard = sum(h for h, _ in losses.values())
    missing = sum(m for _, m in losses.values())
    worst = max(robots.items(), key=lambda kv: kv[1][2]) if robots else None
    title = (f"{a.robots} robot processes + world, {a.scenario}, {sim_end:.0f} sim s "
             f"({wall / 60:.1f} wall min)")
    figure(samples, a.warmup, Path(a.png), title)
    outcome = (f"formed at {result['formed_at'] or float('nan'):.1f} s, final Δ {result['final_delta']:.2f}; died "
               f"{result['died'] or 'none'}; wedged {result['wedged'] or 'none'}" if result else "no result.json")
    md = [f"### Soak: {a.robots} robot processes for {a.duration:g} sim s (bench/bench_soak.py)", "",
          f"Machine: {machine()}. Load average (1, 5, 15 min) {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f} at "
          f"the start, {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} at the end. "
          f"`swarm --scenario {a.scenario} --robots {a.robots} --duration {a.duration:g} --real-time-factor "
          f"{a.real_time_factor:g} --nodes-per-process 1`: reached sim {sim_end:.0f} s in {wall:.0f} wall s "
          f"({sim_end / wall:.2f}x real time over the whole run, start-up included), launcher exit {rc}. "
          f"RSS: VmRSS every {a.every:g} wall s; growth from the first sample at or after sim {a.warmup:g} s "
          f"to the last one. Chirps: a RELIABLE, KEEP_ALL listener in the benchmark's own process, no range "
          f"filter; *missing* = own-call sequence numbers absent between a robot's first and last heard.", "",
          "| | value |", "|---|---|",
          f"| robot processes sampled | {len(robots)} |",
          (f"| robot RSS at baseline, median (range) | {statistics.median(g[0] for g in robots.values()):.1f} MB "
           f"({min(g[0] for g in robots.values()):.1f}-{max(g[0] for g in robots.values()):.1f}) |") if robots else
          "| robot RSS | no samples |",
          (f"| robot RSS at the end, median (range) | {statistics.median(g[1] for g in robots.values()):.1f} MB "
           f"({min(g[1] for g in robots.values()):.1f}-{max(g[1] for g in robots.values()):.1f}) |") if robots else "",
          (f"| robot RSS growth, median; largest | {statistics.median(g[2] for g in robots.values()):+.1f} %; "
           f"{worst[1][2]:+.1f} % ({worst[0]}) |") if worst else "",
          (f"| world RSS baseline -> end | {growth['world'][0]:.1f} -> {growth['world'][1]:.1f} MB "
           f"({growth['world'][2]:+.1f} %) |") if "world" in growth else "",
          f"| robots whose own calls were heard | {len(losses)} |",
          f"| own calls heard (hops 0) | {heard} |",
          f"| own calls missing (reliable messages lost) | {missing} |",
          f"| relayed copies heard | {relayed} |",
          f"| run (result.json) | {outcome} |", "",
          f"![RSS of every process against sim time]({Path(os.path.relpath(a.png, Path(a.doc).parent)).as_posix()})",
          ""]
    text = "\n".join(x for x in md if x is not None)
    Path(a.doc).write_text(text)
    print(text)
    tail = [ln for ln in lines if ln.strip()][-6:]
    print("launcher's last lines:\n" + "".join(tail))
    print(f"wrote {a.doc} and {a.png}")
    return 0 if rc == 0 and missing == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
