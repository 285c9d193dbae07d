"""Is neighbour-limited delivery exact at scale? Every robot's heard set against the ground truth.

Runs the swarm launcher (world + N robot nodes, K per process) with a bag of /world/ground_truth and the
robots' status, then compares what each robot heard with who was within comm_range of it:
- must: senders within comm_range - tol of the robot in at least one ground-truth sample; a robot that
  did not hear one of them missed a neighbour (lost delivery, or a screen that dropped it);
- may:  senders within comm_range + tol in at least one sample; a heard sender outside it is an extra
  (a sender the screen should have dropped).
tol covers what the robot cannot know better: odometry noise on both positions (5 sigma of their
distance) and motion between a sample and the moment a message is judged (both robots at max_speed over
half a sample interval plus --lag sim s). The pairs between the two bounds are the boundary band, counted
but not judged. Exact = no robot misses a must-sender and none hears a sender outside may.

Cases are NxK@RTF: N robots, K nodes per process (1: one process per robot), the world's pace. Two motions:
- still:  speeds 0.005 m/s and no odometry noise, so tol is about a centimetre: a crisp check of delivery
  and screening across processes, packed nodes and the shared screen;
- moving: the default robot (max_speed 0.2 m/s) and world (odom_noise 0.01 m), the wider band.

    .venv/bin/python -m bench.bench_neighbours                          # 40x1@0.8 and 200x20@0.2, both motions
    .venv/bin/python -m bench.bench_neighbours --cases 20x1@1 --motions still --duration 10
Writes docs/_bench_neighbours.md; exits 1 when a case is not exact.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench import bench_swarm
from bench.common import ROOT, machine
from collabots_ros.metrics.heard import SUMMARY, judge, pair_bounds, tolerance, wrong_pairs

SLOW = 0.005  # m/s: every speed limit of the still robots
MOTIONS = {"still": ([f"{p}:={SLOW}" for p in ("max_speed", "wander_speed", "congregate_speed", "pso_v_max")],
                     {"odom_noise": 0.0}),
           "moving": ([], {})}
NOT_RECORDED = ["/clock", "/swarm/*", "/robot_*/odom", "/robot_*/cmd_vel", "/robot_*/proximity",
                "/robot_*/light", "/robot_*/ground", "/robot_*/cliff", "/world/markers*"]


def parse_case(text: str) -> tuple[int, int, float]:
    m = re.fullmatch(r"(\d+)x(\d+)@([\d.]+)", text)
    if not m or int(m.group(1)) < 2 or int(m.group(2)) < 1:
        raise argparse.ArgumentTypeError(f"a case is NxK@RTF with N >= 2, K >= 1, e.g. 40x1@0.8 (got {text!r})")
    return int(m.group(1)), int(m.group(2)), float(m.group(3))


def read_bag(path: Path) -> list[tuple[list[int], np.ndarray]]:
    from collabots_msgs.msg import SwarmGroundTruth
    from rclpy.serialization import deserialize_message

    from collabots_ros.bag.reader import BagReader
    samples = []
    for m in BagReader(path).messages(["/world/ground_truth"]):
        gt = deserialize_message(m.data, SwarmGroundTruth)
        samples.append((list(gt.robot_ids), np.column_stack([np.asarray(gt.x), np.asarray(gt.y)])))
    return samples


def run(n: int, k: int, rtf: float, motion: str, a, tmp: Path) -> dict:
    robot_params, world_over = MOTIONS[motion]
    out = tmp / f"n{n}_k{k}_{motion}"
    bag = out / "truth.mcap"
    cmd = [sys.executable, "-m", "collabots_ros.swarm",
           "--scenario", str(bench_swarm.scenario_for(n, tmp / f"bench{n}.yaml")),
           "--duration", str(a.duration), "--real-time-factor", str(rtf), "--out", str(out), "--progress", "5",
           "--stagger", "0.1", "--nodes-per-process", str(k), "--no-markers", "--record", str(bag),
           "--world-params-file", str(bench_swarm.world_params(world_over, tmp / f"world_{motion}.yaml"))]
    for p in NOT_RECORDED:
        cmd += ["--record-exclude", p]
    for p in robot_params:
        cmd += ["--robot-param", p]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp, check=False)
    wall = time.monotonic() - t0
    row = {"n": n, "k": k, "rtf_asked": rtf, "motion": motion, "rc": proc.returncode, "wall": wall,
           "load": os.getloadavg()[0]}
    heard, delivered = {}, []
    for log in (out / "logs").glob("robot*.log"):
        for rid, dlv, ids in SUMMARY.findall(log.read_text(errors="replace")):
            heard[int(rid)] = {int(i) for i in ids.replace(" ", "").split(",") if i}
            delivered.append(int(dlv))
    if proc.returncode != 0 or not bag.exists() or len(heard) < n:
        row["error"] = (f"launcher exit {proc.returncode}, {len(heard)} of {n} robots summarised, bag "
                        f"{'written' if bag.exists() else 'missing'}: {proc.stdout[-400:]}")
        return row
    samples = read_bag(bag)
    res = json.loads((out / "result.json").read_text())
    speed = SLOW if motion == "still" else a.max_speed
    tol = tolerance(speed, world_over.get("odom_noise", a.odom_noise), a.truth_rate, a.lag)
    must, may = pair_bounds(samples, a.comm_range, tol)
    row.update(judge(heard, must, may), tol=tol, samples=len(samples), sim=res.get("sim_time"),
               delivered=statistics.median(delivered) / max(res.get("sim_time") or a.duration, 1e-9))
    rtf_seen = [float(x) for x in re.findall(r"rtf\s+([\d.]+)", proc.stdout)[1:]]
    row["rtf"] = statistics.median(rtf_seen) if rtf_seen else math.nan
    return row


def write(rows: list[dict], a, load0: tuple[float, float, float]) -> str:
    load1 = os.getloadavg()
    lines = ["## Neighbour-limited delivery at scale: heard sets against the ground truth (bench/bench_neighbours.py)", "",
             (f"Machine: {machine()}. Load average (1, 5, 15 min) {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f} "
              f"at the start, {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} at the end. World + N robot nodes (K per process), "
              f"{a.duration:g} sim s, comm_range {a.comm_range:g} m, bench_swarm's constant-density arena, ground truth at "
              f"{a.truth_rate:g} Hz. still: every speed limit {SLOW} m/s, odom_noise 0; moving: the defaults (max_speed "
              f"{a.max_speed:g} m/s, odom_noise {a.odom_noise:g} m). tol = 5 sqrt(2) odom_noise + 2 max_speed (half a "
              f"sample interval + {a.lag:g} s). Must pairs: within comm_range - tol in some sample; heard: the senders in "
              "each robot's final summary; band: pairs between comm_range - tol and + tol (not judged). Missed = must "
              "senders a robot never heard; extra = heard senders never within comm_range + tol."), "",
             ("| robots | nodes/process | motion | RTF asked / achieved | tol (m) | must pairs | heard pairs | band pairs "
             "| missed | extra | delivered /robot/s | exact | load |"),
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['n']} | {r['k']} | {r['motion']} | {r['rtf_asked']:g} / — | — | — | — | — | — | — | — "
                         f"| run failed: {r['error'][:120]!r} | {r['load']:.0f} |")
            continue
        missed, extra = wrong_pairs(r)
        lines.append(f"| {r['n']} | {r['k']} | {r['motion']} | {r['rtf_asked']:g} / {r['rtf']:.2f} | {r['tol']:.3f} "
                     f"| {r['must_pairs']} | {r['heard_pairs']} | {r['band_pairs']} | {missed} | {extra} "
                     f"| {r['delivered']:.1f} | {'yes' if not missed and not extra else 'no'} | {r['load']:.1f} |")
    for r in rows:
        if r.get("missed") or r.get("extra"):
            lines.append(f"- N={r['n']} K={r['k']} {r['motion']}: missed {r['missed']}, extra {r['extra']}")
    Path(a.out).write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=parse_case, nargs="+", default=[parse_case("40x1@0.8"), parse_case("200x20@0.2")],
                    help="NxK@RTF: robots, nodes per process, the world's pace [40x1@0.8 200x20@0.2]")
    ap.add_argument("--motions", nargs="+", default=list(MOTIONS), choices=list(MOTIONS))
    ap.add_argument("--duration", type=float, default=20.0, help="sim s per run [20]")
    ap.add_argument("--lag", type=float, default=0.3,
                    help="sim s a message may be judged after its sender's position was read [0.3]")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_neighbours.md"))
    a = ap.parse_args()
    if a.duration <= 0 or a.lag < 0:
        ap.error("--duration must be > 0 and --lag >= 0")
    import yaml
    robot = yaml.safe_load((ROOT / "config" / "robot.yaml").read_text())["/**"]["ros__parameters"]
    world = yaml.safe_load((ROOT / "config" / "world.yaml").read_text())
    world = next(iter(world.values()))["ros__parameters"]
    a.comm_range, a.max_speed = float(robot["comm_range"]), float(robot["max_speed"])
    a.odom_noise, a.truth_rate = float(world["odom_noise"]), float(world["ground_truth_rate"])
    load0 = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-neighbours-") as tmp:
        for n, k, rtf in a.cases:
            for motion in a.motions:
                print(f"N={n} K={k} rtf {rtf:g} {motion} ...", flush=True)
                row = run(n, k, rtf, motion, a, Path(tmp))
                rows.append(row)
                if "error" in row:
                    print(f"   failed: {row['error']}", flush=True)
                else:
                    missed, extra = wrong_pairs(row)
                    print(f"   {row['robots']} robots, {row['samples']} samples, tol {row['tol']:.3f} m: must "
                          f"{row['must_pairs']}, heard {row['heard_pairs']}, band {row['band_pairs']}, missed "
                          f"{missed}, extra {extra} "
                          f"(rtf {row['rtf']:.2f}, wall {row['wall']:.0f} s, load {row['load']:.1f})", flush=True)
                write(rows, a, load0)
    print(write(rows, a, load0))
    return 0 if all("error" not in r and not r["missed"] and not r["extra"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
