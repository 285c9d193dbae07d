"""Benchmark: the World alone, N robots driving random commands with all sensors read at 10 Hz.

Prints physics steps per second and the real-time factor (sim seconds per wall second), medians of
a few repeats, and writes docs/_bench_world.md. Usage: python bench/bench_world.py [--quick]
`--crossings` instead measures which gaps and slopes one robot / a linked chain can cross
(the figures quoted in docs/simulation.md).
"""
from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from collabots_ros.sim.physics import World, WorldParams  # noqa: E402
from collabots_ros.sim.scenario import Scenario  # noqa: E402

# (robots, arena side m, start disc radius m, sim seconds, repeats)
CASES = [(10, 8.0, 1.0, 10.0, 5), (100, 12.0, 3.5, 5.0, 3), (500, 24.0, 7.0, 2.0, 2)]


def scenario(n: int, side: float, start_r: float) -> Scenario:
    return Scenario.from_dict({
        "name": f"bench{n}", "seed": 7, "arena": {"width": side, "height": side},
        "terrain": {"roughness": 0.005, "resolution": 64,
                    "obstacles": [{"shape": "box", "center": [side * 0.75, side * 0.3], "size": [0.6, 0.6]},
                                  {"shape": "cylinder", "center": [side * 0.3, side * 0.75], "radius": 0.3}]},
        "targets": [{"center": [side * 0.8, side * 0.8], "radius": 0.5}],
        "robots": {"count": n, "start": {"center": [side / 2, side / 2], "radius": start_r}},
    }, source=f"bench{n}")


def run_once(sc: Scenario, params: WorldParams, sim_seconds: float, sensors: bool = True) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    with World(sc, params) as w:
        ids = w.spawn_robots()
        w.step(int(0.2 / params.time_step))  # settle onto the terrain, not timed
        per_tick = max(1, round(0.1 / params.time_step))  # 10 Hz control + sensing
        ticks = int(sim_seconds / 0.1)
        t0 = time.perf_counter()
        for _ in range(ticks):
            for rid in ids:
                w.set_command(rid, rng.uniform(0.0, params.max_speed), rng.uniform(-1.0, 1.0))
            if sensors:
                w.proximity_many(ids, rng)
                for rid in ids:
                    w.odometry(rid, rng)
                    w.light(rid, rng)
                    w.ground(rid)
            w.step(per_tick)
        wall = time.perf_counter() - t0
        steps = ticks * per_tick
        return steps / wall, steps * params.time_step / wall


def crossing(kind: str, size: float, chain: int, params: WorldParams, seconds: float = 12.0) -> bool:
    """Drive `chain` robots (linked if > 1) at full speed in +x across one zone; True if all got past it."""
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
    for dt_name, dt in (("1/120", 1 / 120), ("1/240", 1 / 240)):
        params = WorldParams(time_step=dt)
        for chain in (1, 2, 3, 4):
            row = [f"{w:.2f}:{'yes' if crossing('gap', w, chain, params) else 'no'}"
                   for w in (0.06, 0.10, 0.14, 0.18, 0.20, 0.24, 0.28)]
            print(f"dt={dt_name} gap   depth 0.12, chain of {chain}: " + "  ".join(row), flush=True)
        row = [f"{a:g}deg:{'yes' if crossing('slope', a, 1, params) else 'no'}"
               for a in (10, 14, 16, 17, 18, 19, 22, 25)]
        print(f"dt={dt_name} slope one robot: " + "  ".join(row), flush=True)
        row = [f"{a:g}deg:{'yes' if crossing('slope', a, 3, params) else 'no'}" for a in (14, 18, 25)]
        print(f"dt={dt_name} slope chain of 3: " + "  ".join(row), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter runs")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "_bench_world.md"))
    ap.add_argument("--crossings", action="store_true", help="measure gap / slope crossings instead")
    args = ap.parse_args()
    if args.crossings:
        crossings()
        return
    try:
        cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if ln.startswith("Model name")), "?")
    except OSError:
        model = platform.processor() or "?"
    import os
    machine = f"{os.cpu_count()} cores, {model}, Python {platform.python_version()}"
    load_before = os.getloadavg()[0]
    rows = []
    for dt_name, dt in (("1/120", 1 / 120), ("1/240", 1 / 240)):
        params = WorldParams(time_step=dt)
        for n, side, start_r, secs, reps in CASES:
            if dt_name == "1/240" and n == 500:
                continue  # the default step is 1/120; one comparison at 1/240 is enough
            if args.quick:
                secs, reps = max(1.0, secs / 4), 1
            sc = scenario(n, side, start_r)
            res = [run_once(sc, params, secs) for _ in range(reps)]
            sps = statistics.median(r[0] for r in res)
            rtf = statistics.median(r[1] for r in res)
            rows.append((dt_name, n, secs, reps, sps, rtf))
            print(f"dt={dt_name:>5}  robots={n:4d}  sim={secs:4.1f}s x{reps}  steps/s={sps:8.1f}  "
                  f"real-time factor={rtf:6.2f}x", flush=True)
    load_after = os.getloadavg()[0]
    base = {r[1]: r for r in rows if r[0] == "1/240"}
    lines = [
        "### World alone (bench/bench_world.py)",
        "",
        f"Machine: {machine}. pybullet DIRECT, one process, one core. Each robot gets a random (v, omega)",
        "command and reads odometry, light, ground and 8 proximity rays (one rayTestBatch for all) at 10 Hz;",
        "heightfield 64x64, roughness 5 mm, 2 obstacles. Medians of the repeats. The 2 cores are shared:",
        f"1-min load average {load_before:.1f} before, {load_after:.1f} after the run (above 2 the figures are low).",
        "",
        "| time_step | robots | sim s x repeats | physics steps/s | real-time factor |",
        "|---|---|---|---|---|",
    ]
    for dt_name, n, secs, reps, sps, rtf in rows:
        lines.append(f"| {dt_name} | {n} | {secs:g} x {reps} | {sps:.0f} | {rtf:.2f}x |")
    ratios = [f"{n} robots: {r[5] / base[n][5]:.2f}x" for r in rows if r[0] == "1/120" and (n := r[1]) in base]
    if ratios:
        lines += ["", "Real-time factor ratio 1/120 over 1/240: " + ", ".join(ratios) + "."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
