"""Benchmark: the World alone, N robots driving random commands with all sensors read at 10 Hz.

Before and after side by side in one run: the baseline is the `collabots_ros` package of a git revision
(`--baseline`, default the last commit before the batched state read), unpacked into a temporary
directory; every measurement runs in its own process on one tree or the other, alternating, the same
workload on both. Prints and writes to docs/_bench_world.md: physics steps per second, the real-time
factor (sim s per wall s) and the world's CPU seconds per robot per sim second, medians of the repeats,
and where one sim second's CPU goes at the largest N (pybullet calls against the rest).

    python -m bench.bench_world [--quick] [--baseline REV]
    python -m bench.bench_world --crossings    # which gaps / slopes one robot or a chain crosses
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, baseline_tree, machine

BASELINE = "c55d288"  # the World before one state read per step and the held drive forces
# (robots, arena side m, start disc radius m, sim seconds, repeats): about 1 robot per m^2 of start disc
CASES = [(10, 8.0, 1.0, 10.0, 3), (100, 12.0, 3.5, 5.0, 3), (500, 24.0, 7.0, 2.0, 3), (1000, 34.0, 10.0, 1.0, 3)]
ROUGH = 0.005  # m, the bench floor's roughness; the "flat floor" variants have none (a plane in pybullet)
# label: (on the baseline tree, batched sensor calls, drive_every (0 = the default), physics backend, roughness)
VARIANTS = {"before": (True, False, 0, "pybullet", ROUGH), "after": (False, False, 0, "pybullet", ROUGH),
            "after, batched sensors": (False, True, 0, "pybullet", ROUGH),
            "after, batched, drive_every 2": (False, True, 2, "pybullet", ROUGH),
            "after, batched, flat floor": (False, True, 0, "pybullet", 0.0),
            "kinematic": (False, True, 0, "kinematic", ROUGH),
            "kinematic, flat floor": (False, True, 0, "kinematic", 0.0)}
PROFILED = ("before", "after, batched sensors", "after, batched, drive_every 2")
# the pybullet calls a sim second's CPU is split by in the profile
TIMED_CALLS = ("stepSimulation", "getContactPoints", "getBasePositionAndOrientation", "getBaseVelocity",
               "applyExternalForce", "applyExternalTorque", "rayTestBatch")


def scenario(n: int, side: float, start_r: float, roughness: float = ROUGH):
    """The bench scenario; its robot count is set past scenario files' 500 limit (1000 robots here)."""
    from collabots_ros.sim.scenario import Scenario
    sc = Scenario.from_dict({
        "name": f"bench{n}", "seed": 7, "arena": {"width": side, "height": side},
        "terrain": {"roughness": roughness, "resolution": 64,
                    "obstacles": [{"shape": "box", "center": [side * 0.75, side * 0.3], "size": [0.6, 0.6]},
                                  {"shape": "cylinder", "center": [side * 0.3, side * 0.75], "radius": 0.3}]},
        "targets": [{"center": [side * 0.8, side * 0.8], "radius": 0.5}],
        "robots": {"count": min(n, 500), "start": {"center": [side / 2, side / 2], "radius": start_r}},
    }, source=f"bench{n}")
    return dataclasses.replace(sc, robots=dataclasses.replace(sc.robots, count=n))


def run_once(n: int, side: float, start_r: float, sim_seconds: float, batched: bool, drive_every: int = 0,
             calls: dict[str, float] | None = None, backend: str = "pybullet", roughness: float = ROUGH) -> dict:
    """One timed run on the collabots_ros importable now; `calls` collects CPU per pybullet call."""
    from collabots_ros.sim.physics import World, WorldParams
    params = WorldParams(drive_every=drive_every) if drive_every else WorldParams()
    rng = np.random.default_rng(0)
    sc = scenario(n, side, start_r, roughness)
    if backend == "kinematic":  # the tree's other backend (sim/flat_world.py; not in the baseline)
        from collabots_ros.sim.flat_world import FlatWorld
        world = FlatWorld(sc, params)
    else:
        world = World(sc, params)
    with world as w:
        ids = w.spawn_robots()
        w.step(round(0.2 / params.time_step))  # settle onto the terrain, not timed
        per_tick = max(1, round(0.1 / params.time_step))  # 10 Hz control + sensing
        ticks = max(1, round(sim_seconds / 0.1))
        if calls is not None:
            _time_calls(calls)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        for _ in range(ticks):
            for rid in ids:
                w.set_command(rid, rng.uniform(0.0, params.max_speed), rng.uniform(-1.0, 1.0))
            w.proximity_many(ids, rng)
            if batched:  # one call per sensor for all robots
                w.odometry_many(ids, rng)
                w.light_many(ids, rng)
                w.ground_many(ids)
            else:  # one call per robot and sensor, as the world node has done
                for rid in ids:
                    w.odometry(rid, rng)
                    w.light(rid, rng)
                    w.ground(rid)
            w.step(per_tick)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        steps = ticks * per_tick
        sim = steps * params.time_step
        return {"steps_per_s": steps / wall, "rtf": sim / wall, "cpu_per_robot": cpu / sim / n, "cpu_per_sim_s": cpu / sim,
                "sim": sim}


def _time_calls(calls: dict[str, float]) -> None:
    """Wrap pybullet's functions so each call's CPU time adds up under its name."""
    import pybullet
    for name in TIMED_CALLS:
        fn = getattr(pybullet, name)

        def timed(*a, _fn=fn, _name=name, **k):
            t0 = time.process_time()
            try:
                return _fn(*a, **k)
            finally:
                calls[_name] = calls.get(_name, 0.0) + time.process_time() - t0
        setattr(pybullet, name, timed)


def worker(args: argparse.Namespace) -> None:
    """Run in a child process: one measurement on the tree given (the child's working directory, so first on
    its path), one JSON line on stdout."""
    import collabots_ros
    assert Path(collabots_ros.__file__).resolve().is_relative_to(Path(args.tree).resolve()), collabots_ros.__file__
    n, side, start_r = args.robots, args.side, args.start_r
    calls: dict[str, float] | None = {} if args.profile else None
    res = run_once(n, side, start_r, args.seconds, args.batched, args.drive_every, calls, args.backend, args.roughness)
    if calls is not None:
        res["calls"] = {k: v / res["sim"] for k, v in calls.items()}
    print(json.dumps(res), flush=True)


def measure(tree: Path, case: tuple, batched: bool = False, drive_every: int = 0, profile: bool = False,
            backend: str = "pybullet", roughness: float = ROUGH) -> dict:
    n, side, start_r, secs, _ = case
    cmd = [sys.executable, "-m", "bench.bench_world", "--worker", "--tree", str(tree), "--robots", str(n), "--side", str(side),
           "--start-r", str(start_r), "--seconds", str(secs), "--drive-every", str(drive_every),
           "--backend", backend, "--roughness", str(roughness)]
    cmd += ["--batched"] * batched + ["--profile"] * profile
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    out = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=tree, env=env)
    if out.returncode != 0:
        sys.exit(f"bench_world: the measurement failed ({' '.join(cmd[2:])}):\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def crossing(kind: str, size: float, chain: int, params, seconds: float = 12.0) -> bool:
    """Drive `chain` robots (linked if > 1) at full speed in +x across one zone; True if all got past it."""
    from collabots_ros.sim.physics import World
    from collabots_ros.sim.scenario import Scenario
    zone: dict = ({"kind": "gap", "center": [3.0, 1.0], "width": size, "length": 2.0, "depth": 0.12, "axis": "x"}
                  if kind == "gap" else
                  {"kind": "slope", "center": [3.0, 1.0], "width": 2.0, "length": 1.0, "angle_deg": size, "axis": "x"})
    spacing = 2 * params.robot_radius + 0.01
    sc = Scenario.from_dict({
        "name": "crossing", "arena": {"width": 6.0, "height": 2.0},
        "terrain": {"roughness": 0.003, "resolution": 48, "difficult_zones": [zone]},
        "targets": [{"center": [5.0, 1.0], "radius": 0.5}],
        "robots": {"count": chain, "positions": [[2.4 - spacing * i, 1.0] for i in range(chain)],
                   "min_spacing": 2 * params.robot_radius},
    })
    past = 3.0 + (size / 2 if kind == "gap" else 0.5) + params.robot_radius
    with World(sc, params) as w:
        w.spawn_robots([0.0] * chain)
        w.step(round(0.2 / params.time_step))
        for i in range(chain - 1):
            ok, reason = w.attach(i, i + 1)
            assert ok, reason
        per = round(0.1 / params.time_step)
        for _ in range(int(seconds / 0.1)):
            for i in range(chain):
                w.set_command(i, params.max_speed, 0.0)
            w.step(per)
        return all(w.ground_truth(i)[0] > past for i in range(chain))


def crossings() -> None:
    from collabots_ros.sim.physics import WorldParams
    for name, params in (("dt=1/120 drive_every=2", WorldParams()), ("dt=1/120 drive_every=1", WorldParams(drive_every=1)),
                         ("dt=1/240 drive_every=1", WorldParams(time_step=1 / 240, drive_every=1))):
        for chain in (1, 2, 3, 4):
            row = [f"{w:.2f}:{'yes' if crossing('gap', w, chain, params) else 'no'}"
                   for w in (0.06, 0.10, 0.14, 0.18, 0.20, 0.24, 0.28)]
            print(f"{name} gap   depth 0.12, chain of {chain}: " + "  ".join(row), flush=True)
        row = [f"{a:g}deg:{'yes' if crossing('slope', a, 1, params) else 'no'}"
               for a in (10, 14, 16, 17, 18, 19, 22, 25)]
        print(f"{name} slope one robot: " + "  ".join(row), flush=True)
        row = [f"{a:g}deg:{'yes' if crossing('slope', a, 3, params) else 'no'}" for a in (14, 18, 25)]
        print(f"{name} slope chain of 3: " + "  ".join(row), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one repeat, shorter runs")
    ap.add_argument("--baseline", default=BASELINE, help=f"git revision measured as 'before' [{BASELINE}]")
    ap.add_argument("--robots", type=int, nargs="*", help="only these robot counts (of 10, 100, 500, 1000)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "_bench_world.md"))
    ap.add_argument("--crossings", action="store_true", help="measure gap / slope crossings instead")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    ap.add_argument("--side", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--start-r", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--batched", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--profile", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--drive-every", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--backend", default="pybullet", help=argparse.SUPPRESS)
    ap.add_argument("--roughness", type=float, default=ROUGH, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        args.robots = args.robots[0]
        worker(args)
        return
    if args.crossings:
        crossings()
        return
    cases = [c for c in CASES if not args.robots or c[0] in args.robots]
    if args.quick:
        cases = [(n, side, r, max(0.2, secs / 5), 1) for n, side, r, secs, _ in cases]
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        before = baseline_tree(args.baseline, Path(tmp), "bench_world")
        for case in cases:
            n, _, _, secs, reps = case
            got: dict[str, list[dict]] = {v: [] for v in VARIANTS}
            for rep in range(reps):  # alternate, so load changes hit all alike
                for variant, (baseline, batched, every, backend, rough) in VARIANTS.items():
                    got[variant].append(measure(before if baseline else ROOT, case, batched, every,
                                                backend=backend, roughness=rough))
                print(f"  robots={n:4d} repeat {rep + 1}/{reps}: rtf "
                      + ", ".join(f"{v} {got[v][-1]['rtf']:.2f}x" for v in VARIANTS)
                      + f" (load {os.getloadavg()[0]:.1f})", flush=True)
            for variant, res in got.items():
                med = {k: statistics.median(r[k] for r in res) for k in ("steps_per_s", "rtf", "cpu_per_robot")}
                rows.append((n, secs, reps, variant, med))
                print(f"robots={n:4d} {variant:24s} steps/s={med['steps_per_s']:8.1f}  rtf={med['rtf']:6.2f}x  "
                      f"CPU/robot/sim s={med['cpu_per_robot'] * 1e3:6.2f} ms", flush=True)
            write(args, rows, None, None, load_before, os.getloadavg())  # a stopped run keeps what it measured
        big = max(cases, key=lambda c: c[0])
        print(f"profile at {big[0]} robots ...", flush=True)
        prof = {v: measure(before if baseline else ROOT, big, batched, every, profile=True)
                for v, (baseline, batched, every, _, _) in VARIANTS.items() if v in PROFILED}
    load_after = os.getloadavg()
    write(args, rows, prof, big, load_before, load_after)


def write(args, rows, prof: dict | None, big: tuple | None, load_before, load_after) -> None:
    base = {r[0]: r[4] for r in rows if r[3] == "before"}
    lines = [
        "### World alone (bench/bench_world.py)",
        "",
        f"Machine: {machine()}. pybullet DIRECT, one process, one core, time step 1/120 s. Each robot gets a",
        "random (v, omega) command and reads odometry, light, ground and 8 proximity rays (one rayTestBatch for",
        "all) at 10 Hz; heightfield 64x64, roughness 5 mm, 2 obstacles, about one robot per m^2 of the start disc.",
        f"\"before\" = `collabots_ros` at {args.baseline} (one body read per call, the drive law every step);",
        "\"after\" = this tree, the same calls; \"after, batched sensors\" = odometry_many / light_many /",
        "ground_many instead of one call per robot; \"drive_every 2\" = the drive law at 60 Hz, its forces held",
        "over two physics steps (an option, not the default); \"flat floor\" = roughness 0 (a plane, no heightfield);",
        "\"kinematic\" = the kinematic backend (physics kinematic, sim/flat_world.py: level discs in numpy, the same",
        "sensor calls, the rough floor as heights only). Each measurement in its own process, variants",
        "alternating, medians of the repeats; CPU = the process's CPU time in the timed loop.",
        f"Load average (1, 5, 15 min) {', '.join(f'{v:.1f}' for v in load_before)} before, "
        f"{', '.join(f'{v:.1f}' for v in load_after)} after the run, on {os.cpu_count()} cores"
        + (" (above 2 the real-time factors are low; CPU per robot is the steadier figure)." if max(load_before[0], load_after[0]) > 2 else "."),
        "",
        "| robots | sim s x repeats | variant | physics steps/s | real-time factor | CPU ms per robot per sim s | CPU after/before |",
        "|---|---|---|---|---|---|---|",
    ]
    for n, secs, reps, variant, med in rows:
        ratio = med["cpu_per_robot"] / base[n]["cpu_per_robot"] if n in base else float("nan")
        lines.append(f"| {n} | {secs:g} x {reps} | {variant} | {med['steps_per_s']:.0f} | {med['rtf']:.2f}x | "
                     f"{med['cpu_per_robot'] * 1e3:.2f} | {ratio:.2f} |")
    if prof is None or big is None:
        lines += ["", "(Run in progress or stopped: the rows above are those measured so far; no profile yet.)"]
        Path(args.out).write_text("\n".join(lines) + "\n")
        return
    lines += ["", f"Where one sim second's CPU goes at {big[0]} robots (pybullet calls timed one by one in a separate run;",
              "the wrapper adds a little to each):", "",
              "| | " + " | ".join(prof) + " |", "|---|" + "---|" * len(prof)]
    names = list(TIMED_CALLS) + ["rest (Python: drive law, contact sums, sensors, commands)", "total"]
    for name in names:
        cells = []
        for res in prof.values():
            total = res["cpu_per_sim_s"]
            v = total if name == "total" else (total - sum(res["calls"].values()) if name.startswith("rest")
                                               else res["calls"].get(name, 0.0))
            cells.append(f"{v:.2f} s ({v / total * 100:.0f}%)")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
