"""Stress the content-filtered swarm topics and count processes that die.

Reproduces, in minutes instead of hours, the abort seen in swarm runs ("pure virtual method called",
exit -6 or -11): N processes, one node each, publish RobotState on a shared topic and subscribe to it
through a content filter whose box follows the process's own moving position (set_content_filter at
--update-hz), as robot nodes do; every --churn seconds one process is stopped and a new one started,
as in the fault-injection test. Variants, run side by side in one invocation:

  writer-filter   Fast DDS default for our QoS: infinite liveliness, so writers evaluate the remote
                  readers' filters themselves (writer-side filtering) and readers filter again
  reader-filter   the writers offer a finite liveliness lease: Fast DDS then filters on the reader
                  side only (DataWriterImpl enables writer-side filtering only for infinite leases)
  recreate        what robot nodes do (collabots_ros.nodes.moving_filter.MovingFilter): a new box is a new
                  subscription, the old one destroyed 1 s later, never set_content_filter
  no-filter       plain subscriptions; range checked in the callback

Prints, per variant, process-starts, unexpected deaths (with exit codes) and messages received.
Usage: python -m bench.cft_stress [--procs 6] [--seconds 60] [--variants writer-filter,reader-filter]
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, commit, machine


VARIANTS = ("writer-filter", "reader-filter", "recreate", "no-filter")


def child(args) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.subscription_content_filter_options import ContentFilterOptions
    from collabots_msgs.msg import RobotState

    from collabots_ros.trust.neighbourhood import FILTER_EXPRESSION, FilterBox
    from collabots_ros.nodes.screen import Topic
    from collabots_ros.nodes.moving_filter import MovingFilter

    rclpy.init(args=None)
    node = rclpy.create_node(f"stress_{args.index}")
    qos = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub_qos = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT)
    if args.variant == "reader-filter":
        pub_qos.liveliness_lease_duration = Duration(seconds=30)
    pub = node.create_publisher(RobotState, "/stress/pose", pub_qos)
    box = FilterBox(1.5, 0.05)
    phase = args.index * 0.7
    state = {"t": 0.0, "rx": 0}

    def xy():
        return 3.0 + 2.0 * math.cos(0.3 * state["t"] + phase), 3.0 + 2.0 * math.sin(0.3 * state["t"] + phase)

    x, y = xy()
    opts = None
    if args.variant != "no-filter":
        opts = ContentFilterOptions(filter_expression=FILTER_EXPRESSION, expression_parameters=box.recentre(x, y))

    def on_msg(m):
        state["rx"] += 1

    if args.variant == "recreate":
        moving = MovingFilter(node, [Topic(RobotState, "/stress/pose", on_msg, qos)], box, grace=1.0)
        moving.update(x, y)
    else:
        subs = [node.create_subscription(RobotState, "/stress/pose", on_msg, qos, content_filter_options=opts)]

    def publish():
        state["t"] += 1.0 / args.pub_hz
        m = RobotState()
        m.robot_id = args.index
        m.x, m.y = xy()
        pub.publish(m)

    def refilter():
        if args.variant == "recreate":
            moving.update(*xy())
        elif args.variant != "no-filter":
            subs[0].set_content_filter(FILTER_EXPRESSION, box.recentre(*xy()))

    node.create_timer(1.0 / args.pub_hz, publish)
    node.create_timer(1.0 / args.update_hz, refilter)
    stop = {"flag": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    while not stop["flag"]:
        rclpy.spin_once(node, timeout_sec=0.05)
    Path(args.report).write_text(json.dumps({"rx": state["rx"]}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def run_variant(variant: str, args, domain: int, workdir: Path) -> dict:
    from collabots_ros.processes import ProcessGroup, isolated_env

    env = isolated_env(domain)
    starts, deaths, rx = 0, [], 0
    with ProcessGroup(workdir / variant) as group:
        def start(i):
            nonlocal starts
            starts += 1
            rep = workdir / f"{variant}_{starts}.json"
            c = group.start(f"p{starts}", [sys.executable, "-m", __spec__.name, "--child", "--index", str(i),
                                           "--variant", variant, "--report", str(rep),
                                           "--pub-hz", str(args.pub_hz), "--update-hz", str(args.update_hz)],
                            env=env)
            c.report = rep
            return c
        live = {i: start(i) for i in range(args.procs)}
        t0 = time.monotonic()
        next_churn = t0 + args.churn
        victim = 0
        next_report = t0 + 10.0
        while time.monotonic() - t0 < args.seconds:
            time.sleep(0.2)
            for i, c in list(live.items()):
                if not c.alive():
                    deaths.append(c.proc.returncode)
                    live[i] = start(i)
            if args.churn > 0 and time.monotonic() >= next_churn:
                next_churn += args.churn
                c = live[victim]
                group.stop(c, sigint_wait=3.0)
                live[victim] = start(victim)
                victim = (victim + 1) % args.procs
            if time.monotonic() >= next_report:
                next_report += 10.0
                print(f"  {variant:14s} {time.monotonic() - t0:5.0f} s | starts {starts:3d} | "
                      f"deaths {len(deaths)}", flush=True)
        group.stop_all()
        for c in group.children:
            rep = getattr(c, "report", None)
            if rep and rep.exists():
                rx += json.loads(rep.read_text())["rx"]
    return {"variant": variant, "starts": starts, "deaths": len(deaths), "codes": deaths, "rx": rx}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--procs", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--pub-hz", type=float, default=20.0)
    ap.add_argument("--update-hz", type=float, default=10.0)
    ap.add_argument("--churn", type=float, default=4.0, help="seconds between stopping/starting a process (0: never)")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--write", default="", help="also write the table as a docs snippet to this path")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--index", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--variant", default="writer-filter", help=argparse.SUPPRESS)
    ap.add_argument("--report", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args)
    variants = [v for v in args.variants.split(",") if v]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        print(f"cft_stress: unknown variant {bad[0]!r} (choose from {', '.join(VARIANTS)})", file=sys.stderr)
        return 2
    from collabots_ros.processes import DomainLease, isolated_env

    results = []
    with DomainLease() as lease, tempfile.TemporaryDirectory() as tmp:
        profile = Path(isolated_env(lease.domain_id)["FASTDDS_DEFAULT_PROFILES_FILE"]).name  # what the children use
        for v in variants:
            results.append(run_variant(v, args, lease.domain_id, Path(tmp)))
    lines = [f"{args.procs} processes, {args.seconds:.0f} s per variant, publish {args.pub_hz:g} Hz, "
             f"filter update {args.update_hz:g} Hz, churn every {args.churn:g} s",
             "",
             "| variant | process starts | unexpected deaths | exit codes | messages received |",
             "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['variant']} | {r['starts']} | {r['deaths']} | "
                     f"{' '.join(map(str, r['codes'])) or '-'} | {r['rx']} |")
    print("\n".join(lines))
    if args.write:
        head = [f"## Content-filter re-subscription under churn ({Path(__file__).relative_to(ROOT)})", "",
                f"Machine: {machine()}; commit {commit()}; {time.strftime('%Y-%m-%d')}; Fast DDS with the children's "
                f"environment of collabots_ros.processes.isolated_env (config/fastdds/{profile}"
                f"{': UDPv4 only, no shared memory' if profile.endswith('_udp.xml') else ''}), one isolated domain. "
                f"`python -m bench.cft_stress {' '.join(sys.argv[1:])}`", ""]
        tail = ["", "- writer-filter / reader-filter call `set_content_filter` on a live subscription, as robot "
                "nodes did before: processes abort (\"pure virtual method called\", -6) or segfault (-11).",
                "- recreate is what robot nodes do now (`collabots_ros/nodes/filtered.py`); its message count "
                "includes the duplicates of the 1 s overlap (several boxes alive at this 10 Hz update rate; a "
                "robot re-centres every 0.5 m, at most every 2.5 s)."]
        Path(args.write).write_text("\n".join(head + lines + tail) + "\n")
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
