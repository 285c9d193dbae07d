"""Discovery benchmark: N participant processes (one rclpy node each, a robot's layout of topics: one shared
pose topic, published and subscribed, plus per-node topics) discover each other with SIMPLE discovery
(UDP unicast on 127.0.0.1, config/fastdds/localhost_udp.xml) and with a Fast DDS discovery server
(the one `swarm --discovery-server start` starts), side by side for each N.

Per run: processes started 0.1 s apart; each reports when it sees all N publishers of the shared topic
(endpoint discovery done) and all N nodes in the graph (participant discovery), or, at the timeout, how
many it saw. Prints a table and writes docs/_bench_discovery.md.

    .venv/bin/python -m bench.bench_discovery [--counts 10 20 40] [--timeout 60]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, machine
from collabots_ros.processes import (
    DomainLease,
    ProcessGroup,
    discovery_server_cmd,
    free_udp_port,
    isolated_env,
)

PER_NODE_TOPICS = 4  # a robot has status, odom, cmd_vel, sensors, ... of its own


def child(index: int, n: int, t0: float, timeout: float) -> None:
    """One participant: report discovery times (wall s since the run's t0) as a JSON line."""
    import rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node(f"disc_{index}")
    node.create_publisher(String, "/bench/pose", 10)
    node.create_subscription(String, "/bench/pose", lambda m: None, 10)
    for k in range(PER_NODE_TOPICS):
        if k % 2:
            node.create_subscription(String, f"/disc_{index}/in{k}", lambda m: None, 10)
        else:
            node.create_publisher(String, f"/disc_{index}/out{k}", 10)
    started = time.time() - t0
    endpoints_at = participants_at = None
    end = time.monotonic() + timeout
    pubs = nodes = 0
    while time.monotonic() < end and (endpoints_at is None or participants_at is None):
        rclpy.spin_once(node, timeout_sec=0.1)
        pubs = node.count_publishers("/bench/pose")
        nodes = len({name for name in node.get_node_names() if name.startswith("disc_")})
        if endpoints_at is None and pubs >= n:
            endpoints_at = time.time() - t0
        if participants_at is None and nodes >= n:
            participants_at = time.time() - t0
    print(json.dumps({"i": index, "started": started, "endpoints_at": endpoints_at,
                      "participants_at": participants_at, "publishers": pubs, "nodes": nodes}), flush=True)
    time.sleep(max(0.0, end - time.monotonic()))  # stay present until every process has had its chance


def one_run(n: int, mode: str, timeout: float, tmp: Path) -> dict:
    with DomainLease() as lease:
        group = ProcessGroup(log_dir=tmp / f"{mode}_{n}")
        try:
            ds = None
            if mode == "server":
                port = free_udp_port()
                group.start("discovery_server", discovery_server_cmd("127.0.0.1", port))
                time.sleep(0.5)
                ds = f"127.0.0.1:{port}"
            env = isolated_env(lease.domain_id, discovery_server=ds)
            env["PYTHONPATH"] = str(ROOT)
            t0 = time.time()
            kids = []
            for i in range(n):
                kids.append(group.start(f"p{i}", [sys.executable, "-m", __spec__.name, "--child", str(i), str(n), repr(t0),
                                                  str(timeout)], env=env))
                time.sleep(0.1)
            last_start = time.time() - t0
            reports = []
            deadline = time.monotonic() + timeout + 30
            while time.monotonic() < deadline:
                reports = [json.loads(ln) for k in kids for ln in k.log_tail(5).splitlines() if ln.startswith("{")]
                if len(reports) == n:
                    break
                time.sleep(0.5)
            peak_load = os.getloadavg()[0]
        finally:
            group.stop_all(sigint_wait=2.0)
    done = [r for r in reports if r["endpoints_at"] is not None and r["participants_at"] is not None]
    # time until each process saw everyone, from that process's own start
    own = [max(r["endpoints_at"], r["participants_at"]) - r["started"] for r in done]
    swarm_done = max((max(r["endpoints_at"], r["participants_at"]) for r in done), default=None)
    return {"n": n, "mode": mode, "reported": len(reports), "complete": len(done),
            "median_own_s": statistics.median(own) if own else None, "max_own_s": max(own) if own else None,
            "all_done_after_last_start_s": (swarm_done - last_start) if swarm_done and len(done) == n else None,
            "min_nodes_seen": min((r["nodes"] for r in reports), default=0),
            "min_publishers_seen": min((r["publishers"] for r in reports), default=0),
            "load_after": peak_load}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[10, 20, 40])
    ap.add_argument("--timeout", type=float, default=60.0, help="wall s each process waits at most [60]")
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_discovery.md"))
    a = ap.parse_args()
    load0 = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_discovery_") as tmp:
        for n in a.counts:
            for mode in ("simple", "server"):
                print(f"N={n} {mode} ...", flush=True)
                r = one_run(n, mode, a.timeout, Path(tmp))
                print("  " + json.dumps(r), flush=True)
                rows.append(r)
    load1 = os.getloadavg()

    def f(x) -> str:
        return "—" if x is None else f"{x:.1f}"
    table = "\n".join(
        f"| {r['n']} | {r['mode']} | {r['complete']}/{r['n']} | {f(r['median_own_s'])} | {f(r['max_own_s'])} | "
        f"{f(r['all_done_after_last_start_s'])} | {r['min_nodes_seen']} | {r['min_publishers_seen']} | "
        f"{r['load_after']:.1f} |" for r in rows)
    ratios = []
    for n in a.counts:
        s, d = [next(r for r in rows if r["n"] == n and r["mode"] == m) for m in ("simple", "server")]
        if s["median_own_s"] and d["median_own_s"]:
            ratios.append(f"N={n}: {d['median_own_s'] / s['median_own_s']:.2f}x")
    md = f"""### Discovery: SIMPLE against a discovery server (bench/bench_discovery.py)

Machine: {machine()}.
N processes, one rclpy node each (a shared topic published and subscribed by all, plus {PER_NODE_TOPICS}
topics of its own), started 0.1 s apart, all over UDP on 127.0.0.1 (config/fastdds/localhost_udp.xml).
`simple`: Fast DDS's SIMPLE discovery (unicast to 127.0.0.1, 100 participants probed). `server`: one
Fast DDS discovery server (`fast-discovery-server`, what `fastdds discovery` runs) and ROS_DISCOVERY_SERVER.
A process is complete when it sees all N publishers of the shared topic and all N nodes; times are wall s
from the moment its node and topics exist; "all after last start" is from the last process's launch until
every process is complete.
Each process waits {a.timeout:g} s at most. 1-min load average {load0[0]:.1f} before, {load1[0]:.1f} after
("load" column: at the end of that run, the benchmark's own N processes included: 40 starting processes load 2 cores to about 25, so at N = 40 times include waiting for CPU).

| N | discovery | complete | median own s | max own s | all after last start s | min nodes seen | min publishers seen | load |
|---|---|---|---|---|---|---|---|---|
{table}

Median time to complete, server over SIMPLE: {", ".join(ratios) or "—"}.
"""
    print(md)
    Path(a.write).write_text(md)
    print(f"wrote {a.write}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]))
    else:
        main()
