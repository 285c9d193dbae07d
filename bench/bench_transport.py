"""Transport benchmark: what UDP only (config/fastdds/localhost_udp.xml) costs or saves against the
LOCALHOST discovery range (rmw_fastrtps's shared memory + UDP), side by side in one run.

Each round runs the world + N robot processes (perimeter8: the robots start in one cluster, so poses do
reach neighbours) once per transport, alternating, and measures over a window:
- CPU per robot process (utime + stime of its process group), per wall s and per sim s;
- pose -> neighbour latency: a probe process publishes RobotState on /bench/pose with the robots' pose QoS
  at 20 Hz, stamped with the wall clock, and another receives it while the swarm runs (p50, p99).
Prints a table and writes docs/_bench_transport.md.

    .venv/bin/python -m bench.bench_transport [--rounds 2] [--window 20]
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
from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env

SCENARIO = ROOT / "test" / "data" / "perimeter8.yaml"
N = 8
TICK = os.sysconf("SC_CLK_TCK")
TRANSPORTS = ("udp_only", "shm_udp")


def transport_env(domain: int, transport: str) -> dict[str, str]:
    env = isolated_env(domain)
    env["PYTHONPATH"] = str(ROOT)
    if transport == "shm_udp":  # what the project used before: rmw_fastrtps adds shared memory itself
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env.pop("FASTDDS_DEFAULT_PROFILES_FILE")
    return env


def group_cpu(pgid: int) -> float:
    total = 0.0
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            f = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(f[2]) == pgid:
            total += (int(f[11]) + int(f[12])) / TICK
    return total


def probe(role: str, seconds: float, out: str | None) -> None:
    """The latency probe (a separate process): 'ping' publishes, 'listen' receives and writes latencies."""
    import rclpy
    from builtin_interfaces.msg import Time
    from collabots_msgs.msg import RobotState

    from collabots_ros.nodes.robot_swarm import POSE_QOS
    rclpy.init()
    node = rclpy.create_node(f"bench_{role}")
    lat: list[float] = []
    if role == "ping":
        pub = node.create_publisher(RobotState, "/bench/pose", POSE_QOS)

        def send() -> None:
            t = time.time()
            m = RobotState(robot_id=0, x=1.0, y=1.0)
            m.header.stamp = Time(sec=int(t), nanosec=int((t % 1) * 1e9))
            pub.publish(m)
        node.create_timer(0.05, send)
    else:
        def on_pose(m) -> None:
            lat.append(time.time() - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))
        node.create_subscription(RobotState, "/bench/pose", on_pose, POSE_QOS)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    if out:
        Path(out).write_text(json.dumps(lat))


def one_run(transport: str, window: float, tmp: Path) -> dict:
    with DomainLease() as lease:
        env = transport_env(lease.domain_id, transport)
        group = ProcessGroup(log_dir=tmp / f"{transport}_{time.monotonic_ns()}")
        try:
            world = group.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args",
                                          "-p", f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0",
                                          "-p", "wait_for_robots:=90.0"], env=env)
            robots = [group.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot",
                                                 "--ros-args", "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}"],
                                  env=env) for i in range(N)]
            clock = group.start("clock", [sys.executable, "-m", __spec__.name, "--clock", str(window + 90)], env=env)
            lat_file = tmp / f"lat_{transport}_{time.monotonic_ns()}.json"
            # wait until the world's clock runs (every robot up), then measure a window
            t_sim0 = _wait_clock(clock, 90.0)
            group.start("ping", [sys.executable, "-m", __spec__.name, "--probe", "ping", str(window + 3)], env=env)
            group.start("listen", [sys.executable, "-m", __spec__.name, "--probe", "listen", str(window + 2), str(lat_file)],
                        env=env)
            time.sleep(1.5)  # the probes discover each other
            cpu0 = [group_cpu(r.pid) for r in robots]
            wcpu0 = group_cpu(world.pid)
            sim0, wall0 = _clock_now(clock), time.monotonic()
            time.sleep(window)
            cpu1 = [group_cpu(r.pid) for r in robots]
            wcpu1 = group_cpu(world.pid)
            sim1, wall1 = _clock_now(clock), time.monotonic()
            deadline = time.monotonic() + 20
            while not lat_file.exists() and time.monotonic() < deadline:
                time.sleep(0.2)
            lat = json.loads(lat_file.read_text()) if lat_file.exists() else []
        finally:
            group.stop_all()
    wall, sim = wall1 - wall0, max(sim1 - sim0, 1e-9)
    per_robot = [(b - a) for a, b in zip(cpu0, cpu1)]
    return {"transport": transport, "wall": wall, "sim": sim, "started_at_sim": t_sim0,
            "cpu_per_robot_per_wall_s": statistics.median(per_robot) / wall,
            "cpu_per_robot_per_sim_s": statistics.median(per_robot) / sim,
            "world_cpu_per_wall_s": (wcpu1 - wcpu0) / wall, "latency": sorted(lat)}


def _clock_now(clock) -> float:
    lines = [ln for ln in clock.log_tail(3).splitlines() if ln.startswith("sim ")]
    return float(lines[-1].split()[1]) if lines else 0.0


def _wait_clock(clock, timeout: float) -> float:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        t = _clock_now(clock)
        if t > 0.5:
            return t
        time.sleep(0.5)
    raise RuntimeError("the world's clock did not start (robots not up?)")


def clock_printer(seconds: float) -> None:
    """Prints the world's sim time every 0.5 s (a separate process, so the bench itself has no DDS)."""
    import rclpy
    from collabots_msgs.msg import WorldStatus
    rclpy.init()
    node = rclpy.create_node("bench_clock")
    last = [0.0]
    node.create_subscription(WorldStatus, "/world/status", lambda m: last.__setitem__(0, m.sim_time), 10)
    end, nxt = time.monotonic() + seconds, 0.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if time.monotonic() >= nxt:
            nxt = time.monotonic() + 0.5
            print(f"sim {last[0]:.2f}", flush=True)


def pct(xs: list[float], q: float) -> float:
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--window", type=float, default=20.0, help="wall s measured per run [20]")
    ap.add_argument("--write", default=str(ROOT / "docs" / "_bench_transport.md"))
    a = ap.parse_args()
    load0 = os.getloadavg()
    runs: dict[str, list[dict]] = {t: [] for t in TRANSPORTS}
    with tempfile.TemporaryDirectory(prefix="bench_transport_") as tmp:
        for r in range(a.rounds):
            for t in TRANSPORTS if r % 2 == 0 else reversed(TRANSPORTS):
                print(f"round {r + 1}/{a.rounds}: {t} ...", flush=True)
                res = one_run(t, a.window, Path(tmp))
                runs[t].append(res)
                lat = res["latency"]
                print(f"  cpu/robot {res['cpu_per_robot_per_wall_s']:.3f} s/s, world {res['world_cpu_per_wall_s']:.3f} "
                      f"s/s, rtf {res['sim'] / res['wall']:.2f}, latency p50 {pct(lat, .5) * 1e3:.2f} ms "
                      f"p99 {pct(lat, .99) * 1e3:.2f} ms (n={len(lat)})", flush=True)
    load1 = os.getloadavg()
    rows, summary = [], {}
    for t in TRANSPORTS:
        lat = sorted(x for r in runs[t] for x in r["latency"])
        s = {"cpu_wall": statistics.median(r["cpu_per_robot_per_wall_s"] for r in runs[t]),
             "cpu_sim": statistics.median(r["cpu_per_robot_per_sim_s"] for r in runs[t]),
             "world": statistics.median(r["world_cpu_per_wall_s"] for r in runs[t]),
             "rtf": statistics.median(r["sim"] / r["wall"] for r in runs[t]),
             "p50": pct(lat, .5) * 1e3, "p99": pct(lat, .99) * 1e3, "n": len(lat)}
        summary[t] = s
        rows.append(f"| {t} | {s['cpu_wall']:.3f} | {s['cpu_sim']:.3f} | {s['world']:.3f} | {s['rtf']:.2f} | "
                    f"{s['p50']:.2f} | {s['p99']:.2f} | {s['n']} |")
    u, m = summary["udp_only"], summary["shm_udp"]
    ratios = (f"Ratios UDP only / shared memory + UDP: CPU per robot per sim s {u['cpu_sim'] / m['cpu_sim']:.2f}x, "
              f"per wall s {u['cpu_wall'] / m['cpu_wall']:.2f}x; latency p50 {u['p50'] / m['p50']:.2f}x, "
              f"p99 {u['p99'] / m['p99']:.2f}x.")
    md = f"""### Transports: UDP only against shared memory (bench/bench_transport.py)

Machine: {machine()}.
World + {N} robot processes (perimeter8, one cluster, real time factor 1.0 asked), {a.rounds} rounds per
transport, alternating, {a.window:g} wall s measured each. `udp_only`: what every child gets now
(SYSTEM_DEFAULT range + config/fastdds/localhost_udp.xml). `shm_udp`: the LOCALHOST range, where
rmw_fastrtps adds shared memory (the transport the freeze came from). Latency: a probe's RobotState on
its own topic, robots' pose QoS, 20 Hz, publish wall clock to receive wall clock, while the swarm runs.
1-min load average {load0[0]:.1f} before, {load1[0]:.1f} after (the load after is the benchmark's own 9 processes; absolute
figures are noisy; the ratio is side by side).

| transport | CPU/robot (s per wall s) | CPU/robot (s per sim s) | world CPU (s per wall s) | rtf | latency p50 (ms) | p99 (ms) | samples |
|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

{ratios}
"""
    print(md)
    Path(a.write).write_text(md)
    print(f"wrote {a.write}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--probe":
        probe(sys.argv[2], float(sys.argv[3]), sys.argv[4] if len(sys.argv) > 4 else None)
    elif len(sys.argv) > 1 and sys.argv[1] == "--clock":
        clock_printer(float(sys.argv[2]))
    else:
        main()
