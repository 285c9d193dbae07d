"""Self-assembly on a gap layout (real pybullet, no ROS): success rate and time to reach the light
against robot count, with and without layer 5; (--slope) linked groups driven straight up a ramp:
does a chain of N climb it; and (--processes) the same gap layouts over real processes, the launcher
(python -m collabots_ros.swarm) once per seed, judged as test/runtime/test_runtime_assembly.py judges a run;
writes docs/_bench_assembly.md.

Usage: python -m bench.bench_assembly [--scenario gap|gap_narrow|gap_two] [--seeds 5] [--until 150]
                                     [--counts 3 4 6 8] [--no-cliff] [--comm-range 1.5] [--layer5 both|on|off]
                                     [--jobs 1] [--append]
       python -m bench.bench_assembly --slope [--angles 25 20] [--counts 4 6 8 10] [--jobs 1] [--append]
       python -m bench.bench_assembly --processes [--scenario gap] [--seeds 5] [--until 150] [--counts 6]
                                     [--real-time-factor 1.5] [--append]
"""
from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from bench.common import ROOT, machine
from collabots_ros.metrics.crossing import far_edge, judge, needed_across
from collabots_ros.sim.assembly_harness import (
    AssemblyHarness,
    HarnessParams,
    gap_scenario,
)
from collabots_ros.sim.physics import World
from collabots_ros.sim.scenario import Scenario

SCENARIOS = ROOT / "config" / "scenarios"


def climb(count: int, angle: float, hinge: bool, until: float = 45.0) -> tuple[bool, float, float, float]:
    """N robots in a line at slope.yaml's ramp foot (tilted to `angle`), linked pair by pair (hinged or
    rigid), all driven forward at 0.2 m/s: (the rear-most got onto the plateau, sim s, its x, CPU s)."""
    d = yaml.safe_load((SCENARIOS / "slope.yaml").read_text())
    zone = d["terrain"]["difficult_zones"][0]
    zone["angle_deg"] = angle
    foot, top = zone["center"][0] - zone["length"] / 2, zone["center"][0] + zone["length"] / 2
    d["robots"] = {"count": count, "positions": [[foot - 0.09 - 0.166 * k, 1.5] for k in range(count)],
                   "min_spacing": 0.16}
    t0 = time.process_time()
    with World(Scenario.from_dict(d, source=f"slope {angle:g} deg, {count} robots")) as w:
        w.spawn_robots([0.0] * count)
        w.step(24)
        for k in range(count - 1):
            ok, why = w.attach(k, k + 1, hinge=hinge)
            assert ok, why
        rear = foot
        while w.sim_time < until:
            for k in range(count):
                w.set_command(k, 0.2, 0.0)
            w.step(12)
            rear = min(w.ground_truth(k)[0] for k in range(count))
            if rear > top + w.params.robot_radius:
                break
        up = rear > top + w.params.robot_radius
        t = w.sim_time
    cpu = time.process_time() - t0
    print(f"  slope {angle:g} deg, {count} robots {'hinged' if hinge else 'rigid'}: climbed {up} at {t:.1f} s, "
          f"rear x {rear:.2f}, cpu {cpu:.1f} s", flush=True)
    return up, t, rear, cpu


def slope_main(args: argparse.Namespace) -> None:
    load0 = os.getloadavg()
    cases = [(a, n, hinge) for a in args.angles for hinge in (False, True) for n in sorted({1, *args.counts})
             if not (n == 1 and hinge)]
    with concurrent.futures.ProcessPoolExecutor(max(1, args.jobs)) as pool:
        futures = {c: pool.submit(climb, c[1], c[0], c[2]) for c in cases}
    rows = []
    for c in cases:
        up, t, rear, cpu = futures[c].result()
        rows.append((f"{c[0]:g}", c[1], "-" if c[1] == 1 else ("hinged" if c[2] else "rigid"),
                     "yes" if up else "no", f"{t:.1f}" if up else "-", f"{rear:.2f}", f"{cpu:.1f}"))
    load1 = os.getloadavg()
    lines = [
        "## Linked groups up slope.yaml's ramp (`python -m bench.bench_assembly --slope`)", "",
        (f"Machine: {machine()}; {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; load average"
         f" (1, 5, 15 min) {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} at the start, {load1[0]:.1f} {load1[1]:.1f}"
         f" {load1[2]:.1f} at the end; {args.jobs} run(s) in parallel."),
        ("N robots in a line at the foot of slope.yaml's 1.0 m ramp (its angle set as below), linked pair by"
         " pair (rigid: World.attach's fixed joint; hinged: attach(hinge=True), a drawbar free in pitch at both"
         " ends), all driven"
         " forward at 0.2 m/s for at most 45 sim s. Climbed: the rear-most robot's centre got onto the plateau."
         " Deterministic (no noise in this probe): one run per case."), "",
        "| angle (deg) | robots | links | climbed | sim s | rear x at the end (m) | CPU s |",
        "|---|---|---|---|---|---|---|",
    ] + ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    old = Path(args.out).read_text() + "\n" if args.append and Path(args.out).exists() else ""
    Path(args.out).write_text(old + "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


def run(count: int, seed: int, assemble: bool, until: float, cliff: bool, scenario: str = "gap",
        comm_range: float = 1.5) -> tuple:
    need = 1 if count == 1 else 3
    t0 = time.process_time()
    with AssemblyHarness(gap_scenario(count, seed, SCENARIOS / f"{scenario}.yaml"), assemble=assemble, seed=seed,
                         params=HarnessParams(cliff=cliff, comm_range=comm_range)) as h:
        r = h.run(until, need)
    cpu = time.process_time() - t0
    print(f"  {scenario} robots {count} layer 5 {'on' if assemble else 'off'} seed {seed}: success {r.success} "
          f"cross {r.cross_time:.1f} s, at target {r.time:.1f} s, crossed {len(r.crossed)}, in gap {len(r.in_gap)}, "
          f"phases {sorted(r.phases.values())}, cpu {cpu:.1f} s", flush=True)
    return r.success, r.time, len(r.crossed), len(r.in_gap), r.max_links, cpu, r.cross_time, r.found_time


def median_or_dash(xs: list[float]) -> str:
    xs = [x for x in xs if math.isfinite(x)]
    return f"{statistics.median(xs):.1f}" if xs else "-"


# --- real processes (--processes): the launcher once per seed, judged as test/runtime/test_runtime_assembly.py


def launch(cmd: list[str], stdout_path: Path, wall_limit: float) -> tuple[int, str]:
    """Run the launcher to its end: (return code, why it ended early or ""). Past wall_limit, or on Ctrl-C
    here, it is stopped as Ctrl-C stops it (SIGINT, then waited for; killed only if it does not end within
    120 s); a KeyboardInterrupt is re-raised once it has ended."""
    with open(stdout_path, "w") as log:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, cwd=ROOT, env=env)
        why, interrupted = "", False
        try:
            proc.wait(timeout=wall_limit)
        except subprocess.TimeoutExpired:
            why = "wall limit"
        except KeyboardInterrupt:
            why, interrupted = "interrupted", True
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            while True:
                try:
                    proc.wait(timeout=120)
                    break
                except subprocess.TimeoutExpired:
                    proc.kill()
                except KeyboardInterrupt:  # a second Ctrl-C: it is still stopping; keep waiting
                    continue
    if interrupted:
        raise KeyboardInterrupt(proc.returncode)
    return proc.returncode, why


def process_run(scenario: str, count: int, seed: int, until: float, rtf: float, tmp: Path, edge: float,
                robot_params: tuple[str, ...] = ()) -> dict:
    """One launcher run on `scenario` with `count` robots and `seed`, judged; raises KeyboardInterrupt with
    the row (args[0]) after stopping the launcher on Ctrl-C."""
    out = tmp / f"{scenario}_n{count}_s{seed}"
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", scenario, "--robots", str(count),
           "--seed", str(seed), "--duration", f"{until:g}", "--until-reached", "3", "--real-time-factor", f"{rtf:g}",
           "--out", str(out), "--progress", "25", "--no-markers"]
    for rp in robot_params:
        cmd += ["--robot-param", rp]
    wall_limit = 180.0 + 5.0 * until / (rtf if rtf > 0 else 1.0)
    load0, t0 = os.getloadavg()[0], time.monotonic()
    interrupted = False
    try:
        rc, why = launch(cmd, tmp / f"{out.name}.stdout", wall_limit)
    except KeyboardInterrupt as e:
        rc, why, interrupted = (e.args[0] if e.args else None), "interrupted", True
    wall, load1 = time.monotonic() - t0, os.getloadavg()[0]
    try:
        result = json.loads((out / "result.json").read_text())
    except (OSError, ValueError):
        result = None
    logs = "\n".join(p.read_text(errors="replace") for p in sorted((out / "logs").glob("robot*.log")))
    sim = result.get("sim_time") if result else None
    world_log = out / "logs" / "world.log"
    if sim is None and world_log.exists():  # no result.json: the world's last progress line
        reached = re.findall(r"sim\s+([\d.]+) s", world_log.read_text(errors="replace"))
        sim = float(reached[-1]) if reached else None
    row = {"scenario": scenario, "count": count, "seed": seed, "rc": rc, "why": why, "sim": sim, "wall": wall,
           "load0": load0, "load1": load1, "died": (result or {}).get("died") or [], "result": result is not None,
           **judge(result, logs, edge, count, (tmp / f"{out.name}.stdout").read_text(errors="replace"))}
    first = row["reached"]
    print(f"  {scenario} robots {count} seed {seed}: rc {rc}{' (' + why + ')' if why else ''}, "
          f"sim {'-' if sim is None else f'{sim:.1f}'} s, wall {wall:.0f} s, links {row['links']}, "
          f"across {len(row['across'])}/{count} (need {needed_across(count)}), "
          f"3 reached, let go {'-' if first is None else f'{first:.1f} s'}, crossed {'yes' if row['crossed'] else 'no'}, "
          f"load {load0:.1f} -> {load1:.1f}", flush=True)
    if interrupted:
        raise KeyboardInterrupt(row)
    return row


def process_rows_table(rows: list[dict]) -> list[str]:
    def status(r: dict) -> str:
        s = "ok" if r["rc"] == 0 else f"rc {r['rc']}"
        if r["why"]:
            s += f" ({r['why']})"
        if not r["result"]:
            s += ", no result.json"
        if r["died"]:
            s += f", died {' '.join(map(str, r['died']))}"
        return s

    out = [("| robots | seed | launcher | sim s reached | wall s | links made | robots across | 3 on the target area,"
            " let go (sim s) | crossed | load at start / end (1 min) |"), "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = (r["count"], r["seed"], status(r), "-" if r["sim"] is None else f"{r['sim']:.1f}", f"{r['wall']:.0f}",
                 r["links"], f"{len(r['across'])}/{r['count']}",
                 "-" if r.get("reached") is None else f"{r['reached']:.1f}",
                 "yes" if r["crossed"] else "no", f"{r['load0']:.1f} / {r['load1']:.1f}")
        out.append("| " + " | ".join(map(str, cells)) + " |")
    return out


def processes_main(args: argparse.Namespace) -> None:
    args.counts = args.counts or [6]
    scen = yaml.safe_load((SCENARIOS / f"{args.scenario}.yaml").read_text())
    edge = far_edge(scen)
    tmp = Path(tempfile.mkdtemp(prefix="bench-assembly-proc-"))
    print(f"{args.scenario}: far edge x {edge:g} m; launcher output under {tmp}", flush=True)
    load0 = os.getloadavg()
    rows: list[dict] = []
    stopped = False
    try:
        for count in args.counts:
            for seed in range(1, args.seeds + 1):
                rows.append(process_run(args.scenario, count, seed, args.until, args.real_time_factor, tmp, edge,
                                        tuple(args.robot_param)))
    except KeyboardInterrupt as e:
        stopped = True
        if e.args and isinstance(e.args[0], dict):
            rows.append(e.args[0])
        print("interrupted: writing the rows done so far", flush=True)
    load1 = os.getloadavg()
    lines = [
        (f"## Self-assembly on {args.scenario}.yaml over real processes (`python -m bench.bench_assembly --processes"
         f" --scenario {args.scenario}`)"), "",
        (f"Machine: {machine()}; {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; load average"
         f" (1, 5, 15 min) {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} at the start, {load1[0]:.1f} {load1[1]:.1f}"
         f" {load1[2]:.1f} at the end; one run at a time."),
        (f"The launcher (`python -m collabots_ros.swarm --scenario {args.scenario} --robots N --seed S --duration"
         f" {args.until:g} --until-reached 3 --real-time-factor {args.real_time_factor:g} --progress 25 --no-markers"
         + "".join(f" --robot-param {rp}" for rp in args.robot_param) + "`):"
         f" the pybullet world and every robot a ROS 2 node, one process per robot up to 12 processes (the launcher's"
         f" default on 2 cores; 14 robots run as 7 processes of 2, logs robots_A-B.log); seeds 1..{args.seeds};"
         f" counts {' '.join(map(str, args.counts))}."
         + (" Interrupted (Ctrl-C): the rows done so far." if stopped else "")),
        (f"Judged as test/runtime/test_runtime_assembly.py judges a run: crossed = at least one link"
         f" made (robot logs' `link attach A-B: ok`), max(3, ceil(N/2)) robots (at most N) with final x beyond the"
         f" far side (x {edge:g} m: the largest gap far edge or ramp crest over {args.scenario}.yaml's zones along"
         f" x), and the run stopped because 3 robots reached the target area holding no link (the chain let them"
         f" go); its sim time is the time column. Launcher: its return code (1: a robot died"
         f" or was wedged; 2: a usage error; 130: interrupted); an interrupted run is listed but not counted"
         f" below."), "",
    ] + process_rows_table(rows) + [""]
    for count in args.counts:
        done = [r for r in rows if r["count"] == count and r["why"] != "interrupted"]
        k = sum(r["crossed"] for r in done)
        t = median_or_dash([r["reached"] for r in done if r["crossed"]])
        lines.append(f"{count} robots: crossed {k} of {len(done)} seeds; median time to 3 on the target area, let go:"
                     f" {t} sim s.")
    old = Path(args.out).read_text() + "\n" if args.append and Path(args.out).exists() else ""
    Path(args.out).write_text(old + "\n".join(lines) + "\n")
    for ln in lines[-len(args.counts):]:
        print(ln)
    print(f"wrote {args.out}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--until", type=float, default=150.0, help="sim-time bound (s)")
    ap.add_argument("--counts", type=int, nargs="+", default=None,
                    help="[3 4 6 8]; --slope: [4 6 8 10 12]; --processes: [6]")
    ap.add_argument("--scenario", default="gap", choices=("gap", "gap_narrow", "gap_two", "slope_group", "slope"))
    ap.add_argument("--robot-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="--processes: passed on to the launcher (e.g. assembly_ramp_chain_length:=12)")
    ap.add_argument("--slope", action="store_true", help="linked groups driven up slope.yaml's ramp instead")
    ap.add_argument("--angles", type=float, nargs="+", default=[25.0, 22.0, 20.0], help="--slope: ramp angles (deg)")
    ap.add_argument("--processes", action="store_true",
                    help="over real processes: the launcher once per seed (seeds 1..--seeds), one run at a time")
    ap.add_argument("--real-time-factor", type=float, default=1.5, help="--processes: the launcher's [1.5]")
    ap.add_argument("--no-cliff", action="store_true", help="robots without the cliff (drop) sensor")
    ap.add_argument("--comm-range", type=float, default=1.5,
                    help="harness: the range (m) RobotState and chirps are heard within [1.5, the robot node's default]")
    ap.add_argument("--layer5", choices=("both", "on", "off"), default="both", help="which cases to run")
    ap.add_argument("--jobs", type=int, default=1,
                    help="runs in parallel (processes); CPU time is per run; ignored with --processes (one at a time)")
    ap.add_argument("--append", action="store_true", help="append the table to --out instead of replacing it")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_assembly.md"))
    args = ap.parse_args()
    if args.slope:
        args.counts = args.counts or [4, 6, 8, 10, 12]
        slope_main(args)
        return
    if args.processes:
        processes_main(args)
        return
    args.counts = args.counts or [3, 4, 6, 8]
    rows = []
    load0 = os.getloadavg()
    modes = {"both": (False, True), "on": (True,), "off": (False,)}[args.layer5]
    cases = [(n, a) for n in sorted({1, *args.counts}) for a in modes]
    with concurrent.futures.ProcessPoolExecutor(max(1, args.jobs)) as pool:
        futures = {(count, assemble, s): pool.submit(run, count, s, assemble, args.until, not args.no_cliff,
                                                       args.scenario, args.comm_range)
                   for count, assemble in cases for s in range(args.seeds)}
    for count, assemble in cases:
        res = [futures[(count, assemble, s)].result() for s in range(args.seeds)]
        ok = [r for r in res if r[0]]
        row = (count, "on" if assemble else "off", f"{len(ok)}/{len(res)}",
               median_or_dash([r[6] for r in res]), median_or_dash([r[7] for r in res]),
               median_or_dash([r[1] for r in ok]),
               f"{statistics.median(r[2] for r in res):g}",
               f"{statistics.median(r[3] for r in res):g}", f"{max(r[4] for r in res)}",
               f"{statistics.median(r[5] for r in res):.1f}")
        print(" | ".join(map(str, row)), flush=True)
        rows.append(row)
    load1 = os.getloadavg()
    lines = [
        (f"## Self-assembly on {args.scenario}.yaml{'' if args.layer5 == 'both' else ', layer 5 ' + args.layer5}"
         f" (`python -m bench.bench_assembly --scenario {args.scenario}"
         f"{'' if args.layer5 == 'both' else ' --layer5 ' + args.layer5}`)"), "",
        (f"Machine: {machine()}; {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; load average"
         f" (1, 5, 15 min) {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} at the start, {load1[0]:.1f} {load1[1]:.1f}"
         f" {load1[2]:.1f} at the end."),
        (f"Real pybullet (dt 1/120), the one simulation loop (sim.loop) at 10 Hz, each robot the real Controller"
        f" (layers 0-4, layer 5 = SelfAssembly when on), cliff sensor {'off' if args.no_cliff else 'on'};"
        f" RobotState and chirps heard within {args.comm_range:g} m;"
        f" seeds 0..{args.seeds - 1}; bound {args.until:g} s sim; counts {' '.join(map(str, sorted({1, *args.counts})))};"
         f" layer 5 {args.layer5}; {args.jobs} run(s) in parallel."),
        ("Success: 3 robots (1 for a lone robot) have reached the target within the bound: on the disc or on its"
        " perimeter ring (centre within ring radius + one body radius of the disc's centre; layer 4 rings the"
        " disc, it does not park robots on it). Time to cross: sim s until 3 robots (1) are past the trench (a"
        " ramp: its crest),"
        " median over the seeds where they got there; found: sim s when the first robot stood on the disc"
        " (median over the seeds where one did); time to the target: median over successes. Crossed / fell"
        " in: medians over seeds; max links: the most at once over all seeds; CPU s per run (process time)."), "",
        "| robots | layer 5 | success | time to cross (s) | found (s) | time to 3 at target (s) | crossed | fell into the gap | max links | CPU s/run |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ] + ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    old = Path(args.out).read_text() + "\n" if args.append and Path(args.out).exists() else ""
    Path(args.out).write_text(old + "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
