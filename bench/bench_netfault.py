"""A network fault between hosts: one robot host's link goes down for some seconds mid-run, then comes back.

Three network namespaces on a bridge (collabots_ros/netns.py; needs root and iproute2) stand for three machines:
the world host (`swarm --world-only`, with the discovery server), robots 0-3 on host a, robots 4-7 on
host b (`swarm --robots-only`). perimeter8, no stop at formation. At --cut-at sim s host b's link is set
down for --cut-for wall s, then up. From the world's log (wall stamp, sim time, robots commanding) and
the world host's series (ordering factor) it reports: robots active before, during and after the cut,
how long until all 8 command again, and the ordering factor around the cut. Writes docs/_bench_netfault.md.

    sudo .venv/bin/python -m bench.bench_netfault [--cut-at 30 70] [--cut-for 8] [--duration 100]

One run per --cut-at: by default one cut while the robots still gather and one after the perimeter formed.
"""
from __future__ import annotations

import argparse
import csv
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, machine
from collabots_ros.netns import TestNet
from collabots_ros.processes import DomainLease, ProcessGroup

SCENARIO = ROOT / "test" / "data" / "perimeter8.yaml"
STATUS = re.compile(r"\[INFO\] \[(\d+\.\d+)\] \[world\]: sim\s+([\d.]+) s .*robots active (\d+)/(\d+)")


def world_timeline(log: Path) -> list[tuple[float, float, int]]:
    """(wall time, sim time, robots commanding) from the world node's once-a-sim-second status lines."""
    out = []
    for line in log.read_text(errors="replace").splitlines():
        m = STATUS.search(line)
        if m:
            out.append((float(m.group(1)), float(m.group(2)), int(m.group(3))))
    return out


def sim_at(timeline, wall: float) -> float:
    before = [s for w, s, _ in timeline if w <= wall]
    return before[-1] if before else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cut-at", type=float, nargs="+", default=[30.0, 70.0],
                    help="sim s at which host b's link goes down, one run each [30 70]")
    ap.add_argument("--cut-for", type=float, default=8.0, help="wall s the link stays down [8]")
    ap.add_argument("--duration", type=float, default=100.0, help="sim s of each run [100]")
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_netfault.md"))
    a = ap.parse_args()
    parts = [f"""### A robot host cut off and back (bench/bench_netfault.py)

Machine: {machine()}.
Three network namespaces on a bridge: the world host (`swarm --world-only`, discovery server), robots 0-3
on host a, robots 4-7 on host b (`swarm --robots-only`), perimeter8 at real time factor 1.0 asked,
{a.duration:g} sim s per run. Host b's link (`ip link set eth0 down` in its namespace) down for
{a.cut_for:g} wall s, then up. "Commanding": robots whose command the world got within its cmd_timeout
(0.5 sim s), from the world's status line once a sim second; robots past it are braked by the world.
"""]
    for cut_at in a.cut_at:
        parts.append(one_run(a, cut_at))
        print(parts[-1], flush=True)
    Path(a.write).write_text("\n".join(parts))
    print(f"wrote {a.write}")


def one_run(a: argparse.Namespace, cut_at: float) -> str:
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench_netfault_") as tmp_s, DomainLease() as lease, \
            TestNet(["world", "a", "b"]) as net:
        tmp = Path(tmp_s)
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        server = f"{net.addr['world']}:11811"
        base = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", "1",
                "--duration", str(a.duration), "--real-time-factor", "1.0", "--domain-id", str(lease.domain_id),
                "--network", "--progress", "10"]
        group = ProcessGroup(log_dir=tmp / "logs")
        try:
            world = group.start("world_host", net.cmd("world", base + [
                "--out", str(tmp / "world"), "--world-only", "--discovery-server", f"start={server}"]), env=env)
            for h, ids in (("a", "0-3"), ("b", "4-7")):
                group.start(f"host_{h}", net.cmd(h, base + ["--out", str(tmp / h), "--robots-only", "--ids", ids,
                                                            "--discovery-server", server]), env=env)
            wlog = tmp / "world" / "logs" / "world.log"
            print("waiting for the world's clock to reach the cut ...", flush=True)
            deadline = time.monotonic() + 600
            while time.monotonic() < deadline:
                tl = world_timeline(wlog) if wlog.exists() else []
                if tl and tl[-1][1] >= cut_at:
                    break
                if not world.alive():
                    raise SystemExit(f"the world host ended early:\n{world.log_tail(20)}")
                time.sleep(0.2)
            cut_wall = time.time()
            net.cut("b")
            print(f"host b cut at sim {world_timeline(wlog)[-1][1]:.1f} s", flush=True)
            time.sleep(a.cut_for)
            net.mend("b")
            mend_wall = time.time()
            print(f"host b back after {a.cut_for:g} wall s", flush=True)
            world.proc.wait(timeout=900)
        finally:
            group.stop_all()
        tl = world_timeline(wlog)
        host_b = (tmp / "logs" / "host_b.log").read_text(errors="replace")
        series = list(csv.DictReader((tmp / "world" / "series.csv").open()))
    load1 = os.getloadavg()
    t_cut, t_mend = sim_at(tl, cut_wall), sim_at(tl, mend_wall)
    before = [n for w, s, n in tl if w < cut_wall][-5:]
    during = [n for w, s, n in tl if cut_wall + 1.5 <= w <= mend_wall]
    rejoin = next(((w - mend_wall, s) for w, s, n in tl if w > mend_wall and n == 8), None)

    def delta_near(t: float) -> float:
        rows = [r for r in series if float(r["t"]) <= t]
        return float(rows[-1]["delta"]) if rows else float("nan")
    dmax_after = max((float(r["delta"]) for r in series if float(r["t"]) > t_mend), default=float("nan"))
    died_b = "exited unexpectedly" in host_b
    split = " (robots 0-3 went on, 4-7 were braked by the world's cmd_timeout)" if set(during) == {4} else ""
    window = [float(r["delta"]) for r in series if t_cut <= float(r["t"]) <= t_mend + 10.0]
    return f"""Cut at sim {t_cut:.1f} s, up again at sim {t_mend:.1f} s (1-min load average {load0[0]:.1f} before,
{load1[0]:.1f} after):

- Robots commanding: {before} before the cut, {sorted(set(during))} while host b was cut off{split}; all 8 again
  {f"{rejoin[0]:.1f} wall s after the link came back (sim {rejoin[1]:.1f} s)" if rejoin else "never, within the run"}.
  Host b's robot processes {"exited (see its log)" if died_b else "kept running throughout"}.
- Ordering factor (world host's measurement): {delta_near(t_cut):.2f} at the cut, lowest
  {min(window, default=float("nan")):.2f} from the cut to 10 sim s after the link came back,
  {delta_near(t_mend + 10.0):.2f} 10 sim s after it, best {dmax_after:.2f} after it, {delta_near(1e9):.2f} at the end.
"""


if __name__ == "__main__":
    main()
