"""The speed figures the runtime tests assert behaviour around, measured (a test asserts behaviour, a bench
reports speed). Each section sets up what its test does, with the test's own helpers (so it lives in test/,
beside them, and bench/ imports nothing from test/), and reports:

  flood     robot 0's CPU (cores) and RobotStates per wall s during test_runtime_flood.py's oversized flood
  replay    record -> replay -> record again (test_bag_dds.py): inter-message gap error p50/p90 (ms); the
            wall s a looping replay takes to stop on SIGINT
  launcher  wall s a 4-robot `swarm` takes to stop on Ctrl-C (test_runtime_launcher.py)
  params    the world's pace (sim s per wall s) before and after real_time_factor is set to 0.2 at run time
            (test_runtime_params.py)

Run on an idle machine: .venv/bin/python test/timings.py [--sections flood replay launcher params]
[--repeats 3] [--doc docs/_bench_test_timings.md]
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
for d in (ROOT, ROOT / "test" / "bag", ROOT / "test" / "runtime"):  # the tests' helpers, as pytest finds them
    sys.path.insert(0, str(d))

from bench.common import commit, emit, load_average, machine, median, wait_for_idle  # noqa: E402

SECTIONS = ("flood", "replay", "launcher", "params")


def env_for(lease) -> dict[str, str]:
    from collabots_ros.processes import isolated_env
    env = isolated_env(lease.domain_id)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def flood(env: dict[str, str], tmp: Path) -> dict[str, float]:
    from collabots_msgs.msg import PheromoneDeposit, RobotState, RobotStatus
    from ros_probe import probe_node
    from test_runtime_flood import FLOOD_S, SCENARIO, attack_payloads, cpu_seconds

    from collabots_ros.nodes.robot_swarm import EVENT_QOS, POSE_QOS
    from collabots_ros.processes import ProcessGroup
    payloads = attack_payloads()
    with ProcessGroup(log_dir=tmp / "flood") as procs:
        procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p",
                              f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0", "-p", "wait_for_robots:=60.0",
                              "-p", "lockstep:=false"], env=env)
        robots = [procs.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args", "-p",
                                             f"robot_id:={i}", "-r", f"__ns:=/robot_{i}", "-p", "comm_range:=1.0",
                                             "-p", "lockstep:=false", "-p", "max_speed:=0.005"], env=env)
                  for i in range(2)]
        status: list = []
        states: list[float] = []
        with probe_node(env, "bench_attacker") as node:
            node.create_subscription(RobotStatus, "/robot_0/status", status.append, 10)
            node.create_subscription(RobotState, "/swarm/pose",
                                     lambda m: states.append(time.monotonic()) if m.robot_id == 0 else None, POSE_QOS)
            dep_pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
            pose_pub = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
            if not node.spin_until(lambda: status and 1 in status[-1].heard, 90):
                raise RuntimeError("robot 0 never heard robot 1")
            node.spin_until(lambda: False, 1.0)
            cpu0, t0, k = cpu_seconds(robots[0].pid), time.monotonic(), 0
            while time.monotonic() - t0 < FLOOD_S:
                for topic, pub in (("pheromone", dep_pub), ("pose", pose_pub)):
                    pub.publish(payloads[topic][k % len(payloads[topic])])
                k += 1
                node.spin_until(lambda: False, 0.05)
            wall = time.monotonic() - t0
            cpu = cpu_seconds(robots[0].pid) - cpu0
    during = [t for t in states if t0 <= t <= t0 + wall]
    return {"cpu_cores": cpu / wall, "states_per_s": len(during) / wall}


def replay(env: dict[str, str], tmp: Path) -> dict[str, float]:
    from test_bag_dds import PUBLISHER, by_topic, finish, interrupt, record_cmd, replay_cmd, wait_for
    from test_bag_file import third_party_bag

    from collabots_ros.bag.reader import BagReader
    from collabots_ros.processes import ProcessGroup
    first, second = tmp / "first.mcap", tmp / "second.mcap"
    for p in (first, second):
        p.unlink(missing_ok=True)
    with ProcessGroup(log_dir=tmp / "replay") as procs:
        rec = procs.start("record1", record_cmd(first), env=env)
        pub = procs.start("publisher", [sys.executable, PUBLISHER, "--robots", "2", "--duration", "2",
                                        "--kinds", "pose", "odom"], env=env)
        finish(pub)
        interrupt(rec)
        rec2 = procs.start("record2", record_cmd(second), env=env)
        play = procs.start("replay", replay_cmd(first, "--wait-for-subscribers", "20"), env=env)
        finish(play)
        interrupt(rec2)
        loop = tmp / "loop.mcap"
        loop.unlink(missing_ok=True)
        third_party_bag(loop, count=10)
        child = procs.start("looping", replay_cmd(loop, "--loop"), env=env)
        wait_for(lambda: "bag time" in child.log_tail(5), 20, "replay progress")
        t0 = time.monotonic()
        interrupt(child)
        stop_s = time.monotonic() - t0
    a, b = by_topic(BagReader(first)), by_topic(BagReader(second))
    err_ms = []
    for topic in a:
        da = [y.log_time - x.log_time for x, y in zip(a[topic], a[topic][1:])]
        db = [y.log_time - x.log_time for x, y in zip(b.get(topic, []), b.get(topic, [])[1:])]
        err_ms += [abs(x - y) / 1e6 for x, y in zip(da, db)]
    err_ms.sort()
    return {"gap_err_p50_ms": median(err_ms), "gap_err_p90_ms": err_ms[int(0.9 * len(err_ms))] if err_ms else float("nan"),
            "sigint_stop_s": stop_s}


def launcher(env: dict[str, str], tmp: Path) -> dict[str, float]:
    from pids import launcher_pids, reap, start_swarm
    out = tmp / "launcher"
    proc = start_swarm(out, dict(env), 4, "--progress", "2")
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=3.0, timeout=90)
        if not pids:
            raise RuntimeError("".join(lines))
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
        return {"ctrl_c_stop_s": time.monotonic() - t0}
    finally:
        reap(proc, pids)


def params(env: dict[str, str], tmp: Path) -> dict[str, float]:
    from collabots_msgs.msg import WorldStatus
    from rcl_interfaces.srv import SetParameters
    from ros_probe import probe_node
    from test_runtime_params import SCENARIO, _set

    from collabots_ros.processes import ProcessGroup
    with ProcessGroup(log_dir=tmp / "params") as procs:
        procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p",
                              f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0", "-p", "lockstep:=false",
                              "-p", "wait_for_robots:=2.0"], env=env)
        world: list = []
        with probe_node(env, "bench_pace") as node:
            node.create_subscription(WorldStatus, "/world/status", world.append, 10)
            client = node.create_client(SetParameters, "/world/set_parameters")

            def pace(seconds):
                node.spin_until(lambda: False, 0.5)
                t0, w0 = world[-1].sim_time, time.monotonic()
                node.spin_until(lambda: False, seconds)
                return (world[-1].sim_time - t0) / (time.monotonic() - w0)

            if not node.spin_until(lambda: len(world) >= 2, 60):
                raise RuntimeError("no /world/status")
            before = pace(4.0)
            _set(node, client, "real_time_factor", 0.2)
            node.spin_until(lambda: world[-1].target_real_time_factor == 0.2, 15)
            after = pace(6.0)
    return {"pace_at_1.0": before, "pace_at_0.2": after}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    ap.add_argument("--repeats", type=int, default=3, help="runs of each section; the table gives each figure's "
                                                           "median and range [3]")
    ap.add_argument("--doc", default=None, help="write the table here too (e.g. docs/_bench_test_timings.md)")
    ap.add_argument("--idle", type=float, default=2.5, help="wait until the 1-minute load is below this [2.5]")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error(f"--repeats must be >= 1 (got {a.repeats})")
    from collabots_ros.processes import DomainLease
    load0 = wait_for_idle(a.idle)
    lines = ["## The runtime tests' speed figures (test/timings.py)", "",
             "What the tests asserted as thresholds before they asserted only behaviour: robot 0's CPU and RobotState "
             "rate under test_runtime_flood.py's oversized flood; record, replay, record again (test_bag_dds.py): the "
             "inter-message gap error; a looping replay's and a 4-robot launcher's stop on SIGINT; the world's pace "
             "before and after real_time_factor 0.2 is set at run time (test_runtime_params.py).", "",
             "| section | figure | median | min | max | runs |", "|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="bench_timings_") as tmp, DomainLease() as lease:
        env = env_for(lease)
        for name in a.sections:
            runs = [globals()[name](env, Path(tmp)) for _ in range(a.repeats)]
            for key in runs[0]:
                xs = [r[key] for r in runs]
                lines.append(f"| {name} | {key} | {median(xs):.3g} | {min(xs):.3g} | {max(xs):.3g} | {len(xs)} |")
    lines += ["", f"Machine: {machine()}; commit {commit()}; load {load0:.1f} at the start, {load_average():.1f} at "
              "the end."]
    emit(lines, a.doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
