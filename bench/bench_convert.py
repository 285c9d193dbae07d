"""CPU cost of each message <-> core conversion the nodes run per message (collabots_ros.nodes.convert),
no DDS: the baseline for cutting per-message CPU. Writes docs/_bench_convert.md.

Usage: python -m bench.bench_convert [--number 5000] [--repeats 15]
"""
from __future__ import annotations

import argparse
import datetime
import math
import os
import statistics
import time
import timeit
from pathlib import Path

import numpy as np
from collabots_msgs.msg import StepCommand
from rclpy.serialization import deserialize_message, serialize_message

from bench.common import ROOT, machine
from collabots_ros.behaviour.perception import Action, Advertised, ChirpOut, Layer
from collabots_ros.trust.neighbourhood import Limits
from collabots_ros.nodes import convert
from collabots_ros.trust import plausibility
from collabots_ros.nodes import world_convert


def samples(chirp_kind: int = 0) -> tuple:
    """(stamp, odometry, action, RobotState, Chirp): one robot's typical messages, for the message benchmarks."""
    stamp = convert.to_time(12.5)
    odom = convert.odometry(3, stamp, 1.0, 2.0, 0.7, 0.1, -0.2, 0.3)
    act = Action(v=0.1, omega=0.0, layer=int(Layer.GUIDED),
                 state=Advertised(fitness=0.4, best_x=1.0, best_y=1.0, target_x=5.0, target_y=6.0,
                                  target_radius=0.3, links=(1, 2), heading_vote=0.3))
    state = convert.robot_state(4, odom, 0.5, act, False)
    chirp = convert.chirp_msg(5, 0.5, 0.75, ChirpOut(origin=2, seq=8, kind=chirp_kind, target_x=6.0, target_y=7.0,
                                                     target_radius=0.5, strength=0.8, hops=1), stamp)
    return stamp, odom, act, state, chirp


def cases() -> dict:
    stamp, odom, act, state, chirp = samples()
    angles = np.linspace(-math.pi, math.pi, 8, endpoint=False)
    scan = world_convert.proximity_scan(3, stamp, angles, np.full(8, 0.3), 0.08, 0.582)
    lim = Limits()
    angles16, ranges16 = np.linspace(-math.pi, math.pi, 16, endpoint=False), np.full(16, 0.3)
    command = serialize_message(StepCommand(robot_id=3, period=12, phase=StepCommand.COMMAND, v=0.1, omega=-0.3,
                                            states_sent=6, chirps_sent=1, deposits_sent=2))
    return {
        "robot: RobotState -> check + Neighbour": lambda: (plausibility.state_reject_reason(state, lim),
                                                          convert.neighbour_from_state(state, 12.5, 1023)),
        "robot: Chirp -> check + ChirpHeard": lambda: (plausibility.chirp_reject_reason(chirp, lim),
                                                      convert.chirp_heard(chirp, 12.5)),
        "robot: Odometry + LaserScan -> Perception": lambda: convert.perception(12.5, odom, scan, 0.4, False,
                                                                               0.0, {}, []),
        "robot: Action -> RobotState": lambda: convert.robot_state(3, odom, 0.5, act, False),
        "robot: ChirpOut -> Chirp": lambda: convert.chirp_msg(3, 1.0, 2.0, ChirpOut(
            origin=3, seq=1, kind=0, target_x=6.0, target_y=7.0, target_radius=0.5, strength=1.0, hops=0), stamp),
        "world: Odometry": lambda: convert.odometry(3, stamp, 1.0, 2.0, 0.7, 0.1, -0.2, 0.3),
        "world: LaserScan (8 rays)": lambda: world_convert.proximity_scan(3, stamp, angles, np.full(8, 0.3), 0.08, 0.582),
        "world: Illuminance + Range": lambda: (world_convert.illuminance(3, stamp, 0.4),
                                               world_convert.cliff_range(3, stamp, 0.0, 0.05)),
        # lockstep: per robot and period, the world builds a frame and takes a command
        "world: SensorFrame (16 rays)": lambda: world_convert.sensor_frame(
            3, 12, stamp, 15, (1.0, 2.0, 0.7, 0.1, -0.2, 0.3), ranges16, angles16, 0.08, 0.4, 0.5, False, 0.05, 0.1, []),
        "world: StepCommand bytes -> message": lambda: deserialize_message(command, StepCommand),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "_bench_convert.md")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = []
    for name, fn in cases().items():
        # CPU time, not wall time: the machine is shared
        t = [timeit.timeit(fn, number=a.number, timer=time.process_time) / a.number * 1e6 for _ in range(a.repeats)]
        rows.append((name, statistics.median(t), min(t)))
        print(f"{name}: median {rows[-1][1]:.2f} us CPU, min {rows[-1][2]:.2f} us", flush=True)
    load1 = os.getloadavg()[0]
    about = (f"Machine: {machine()}, "
             f"{datetime.date.today()}; 1-min load {load0:.1f} before, {load1:.1f} after. CPU microseconds per "
             f"call (time.process_time), {a.repeats} repeats of {a.number} calls, no DDS.")
    lines = ["## Message conversion per message (bench/bench_convert.py)", "", about, "",
             "| conversion | median [us] | min [us] |", "|---|---|---|"]
    lines += [f"| {n} | {m:.2f} | {lo:.2f} |" for n, m, lo in rows]
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
