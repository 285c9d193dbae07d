"""Content-filtered readers against plain ones: the fraction of samples delivered as writers and readers grow.

K robot-like nodes in one process (one DDS participant, as `robot --ids`), each publishing RobotState at 5 Hz
on one topic and subscribing to it (raw), with a content filter every sample passes (its own box
parameters) or with none. Delivered fraction = samples a reader took from a writer / samples that writer
sent (median over all reader-writer pairs). Each configuration runs in a child process in its own
isolated domain.

    .venv/bin/python -m bench.bench_cft_readers [--nodes 2 4 6 8 12] [--seconds 8]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path


def child(k: int, use_filter: bool, seconds: float) -> dict:
    import rclpy
    from collabots_msgs.msg import RobotState
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from rclpy.subscription_content_filter_options import ContentFilterOptions

    from collabots_ros.trust.neighbourhood import FILTER_EXPRESSION
    from collabots_ros.nodes.robot_swarm import POSE_QOS
    rclpy.init()
    ex = SingleThreadedExecutor()
    got: dict[int, dict[int, set]] = {i: {} for i in range(k)}
    sent: dict[int, list[int]] = {i: [] for i in range(k)}
    for i in range(k):
        node = rclpy.create_node("robot", namespace=f"/robot_{i}")
        pub = node.create_publisher(RobotState, "/bench/pose", POSE_QOS)

        def take(data, i=i):
            m = deserialize_message(data, RobotState)
            got[i].setdefault(m.robot_id, set()).add(int(m.fitness))

        opts = (ContentFilterOptions(filter_expression=FILTER_EXPRESSION,
                                     expression_parameters=[f"{-10.0 - 0.01 * i:.6f}", "10.0", "-10.0", "10.0"])
                if use_filter else None)
        node.create_subscription(RobotState, "/bench/pose", take, POSE_QOS, content_filter_options=opts, raw=True)

        def tick(pub=pub, i=i):
            seq = len(sent[i]) + 1
            pub.publish(RobotState(robot_id=i, x=1.0, y=1.0, fitness=float(seq)))
            sent[i].append(seq)

        node.create_timer(0.2, tick)
        ex.add_node(node)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.05)
    # count from the 6th sample on (discovery within the process) to the one before the last (in flight)
    fractions = []
    for r, heard in got.items():
        for w, seqs in sent.items():
            if w != r and len(seqs) > 7:
                want = set(seqs[5:-1])
                fractions.append(len(heard.get(w, set()) & want) / len(want))
    return {"nodes": k, "filter": use_filter, "delivered": statistics.median(fractions),
            "worst": min(fractions), "sent": statistics.median(len(s) for s in sent.values()),
            "cpu_s": time.process_time()}


def per_message_cpu() -> tuple[float, float]:
    """CPU microseconds to read the sender position from a RobotState's bytes, and to deserialise it (the cost
    a broadcast receiver pays for every message, out of range or not)."""
    from collabots_msgs.msg import RobotState
    from rclpy.serialization import deserialize_message, serialize_message

    from collabots_ros.nodes.screen import sender_position
    data = serialize_message(RobotState(robot_id=3, x=1.25, y=-7.5))

    def us(f, n=20000):
        runs = []
        for _ in range(5):
            t = time.process_time()
            for _ in range(n):
                f()
            runs.append((time.process_time() - t) / n * 1e6)
        return statistics.median(runs)
    return us(lambda: sender_position(data)), us(lambda: deserialize_message(data, RobotState))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, nargs="+", default=[2, 4, 6, 8, 12])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--child", nargs=2, metavar=("K", "FILTER"), help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help="write the table (markdown) here too")
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(int(a.child[0]), a.child[1] == "1", a.seconds)), flush=True)
        os._exit(0)  # rclpy teardown is not what is measured
    from collabots_ros.processes import DomainLease, isolated_env
    load0 = os.getloadavg()[0]
    rows = []
    for k in a.nodes:
        for f in (True, False):
            with DomainLease() as lease:
                r = subprocess.run([sys.executable, "-m", __spec__.name, "--child", str(k), "1" if f else "0", "--seconds",
                                    str(a.seconds)], env=isolated_env(lease.domain_id), capture_output=True,
                                   text=True, timeout=120 + a.seconds, check=False)
            out = r.stdout.strip().splitlines()
            if r.returncode != 0 or not out:
                print(f"{k:3d} nodes, filter {'on ' if f else 'off'}: child failed (exit {r.returncode}): "
                      f"{r.stderr.strip().splitlines()[-1:]}", flush=True)
                continue
            row = json.loads(out[-1])
            rows.append(row)
            print(f"{k:3d} nodes, filter {'on ' if f else 'off'}: delivered {row['delivered']:.2f} "
                  f"(worst pair {row['worst']:.2f}), {row['sent']:.0f} sent per writer", flush=True)
    lines = [(f"Machine: {os.cpu_count()} cores, Python {platform.python_version()}, load {load0:.1f} at the start, "
              f"{os.getloadavg()[0]:.1f} at the end; {a.seconds:g} s per configuration, RobotState at 5 Hz per node."), "",
             "| nodes (writers = readers) | content filter | delivered fraction (median pair) | worst pair |",
             "|---|---|---|---|"]
    lines += [f"| {r['nodes']} | {'on' if r['filter'] else 'off'} | {r['delivered']:.2f} | {r['worst']:.2f} |"
              for r in rows]
    peek, full = per_message_cpu()
    lines += ["", (f"Per message, CPU: the sender position read from the bytes {peek:.2f} us, the whole RobotState "
                   f"deserialised {full:.1f} us (median of 5 x 20,000).")]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
