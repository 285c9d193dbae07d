"""Fault tolerance as a rate: kill a fraction of the robots (random ids, random sim times in the first half
of the run) and count the runs in which the survivors still form a perimeter.

Real processes: every run is `swarm --until-formed --kill ID@T ...` (world + one process per robot over
Fast DDS, pybullet). A run counts as formed only by the survivors: the measurement drops a killed robot
from the ordering factor the moment it is killed (Δ over the n robots still running, series.csv's `n`),
so "formed" here is Δ >= 0.8 held for 3 sim s after the last kill, with n = the survivors; a perimeter
reached before a kill and broken by it does not count. Every run is appended to a JSON-lines file as it
ends, so a long sweep can be split over several invocations; the table in docs/_bench_faults.md is
rendered from every run recorded there.

With no options it runs the real-process rows: default and perimeter8, 10/25/40 % killed, seeds 1-5 (30 runs,
a few hours at real time). A later run of the same scenario, fraction and seed supersedes the recorded one;
each run records the commit it measured (the table's *code*).

    .venv/bin/python -m bench.bench_faults                  # real processes: default + perimeter8, 10/25/40 %, 5 seeds
    .venv/bin/python -m bench.bench_faults --scenario default --fractions 0.25 --seeds 1 2 3 4 5
    .venv/bin/python -m bench.bench_faults --kinematic 12 --bodies-stay --seeds 1 2 3 4 5 6 7 8 9 10 --duration 200
    .venv/bin/python -m bench.bench_faults --harness --scenario test/data/perimeter8.yaml --seeds 1 2 3 4 5 6 7 8 9 10
    .venv/bin/python -m bench.bench_faults --render   # the table from the recorded runs only
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, commit
from collabots_ros.sim.scenario import load_scenario

RUNS = ROOT / "bench" / "data" / "faults_runs.jsonl"
DOC = ROOT / "docs" / "_bench_faults.md"
FORMED_DELTA, HOLD = 0.8, 3.0  # the launcher's --target-ordering and --hold defaults


def kill_plan(n: int, fraction: float, seed: int, duration: float) -> list[tuple[int, float]]:
    """round(fraction * n) distinct random ids, each at a random sim time in (5, duration / 2)."""
    k = round(fraction * n)
    rng = np.random.default_rng([seed, round(fraction * 1000), n])
    ids = sorted(int(i) for i in rng.choice(n, size=k, replace=False))
    return [(i, round(float(rng.uniform(5.0, duration / 2)), 1)) for i in ids]


def formed_by_survivors(series: Path, survivors: int, after: float) -> float | None:
    """Start of the first stretch, after the last kill, with n == survivors and Δ >= 0.8 for HOLD sim s."""
    held = None
    with series.open() as f:
        for row in csv.DictReader(f):
            t, d, n = float(row["t"]), float(row["delta"]), int(row["n"])
            if t < after or n != survivors or d < FORMED_DELTA:
                held = None
                continue
            held = t if held is None else held
            if t - held >= HOLD:
                return held
    return None


def run_one(scenario: str, n: int, fraction: float, seed: int, duration: float, rtf: float) -> dict:
    plan = kill_plan(n, fraction, seed, duration)
    # kept for diagnosis (logs, series, arena.png, result.json); out/ is not committed
    out = ROOT / "out" / "bench_faults" / f"{Path(scenario).stem}_{round(fraction * 100)}_{seed}_{int(time.time())}"
    out.mkdir(parents=True, exist_ok=True)
    cmd = [str(ROOT / ".venv" / "bin" / "python"), "-m", "collabots_ros.swarm", "--scenario", scenario,
           "--seed", str(seed), "--duration", str(duration), "--until-formed", "--no-markers",
           "--real-time-factor", str(rtf), "--out", str(out), "--progress", "10"]
    for rid, t in plan:
        cmd += ["--kill", f"{rid}@{t}"]
    load0, w0 = os.getloadavg()[0], time.monotonic()
    p = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=duration * 8 + 120)
    wall = time.monotonic() - w0
    (out / "swarm.out").write_text(p.stdout + p.stderr)
    res = json.loads((out / "result.json").read_text())
    series = out / "series.csv"
    last_kill = max((t for _, t in plan), default=0.0)
    formed_at = formed_by_survivors(series, n - len(plan), last_kill)
    killed_ok = all(f"killing robot {rid} " in p.stdout for rid, _ in plan)
    return {"scenario": Path(scenario).stem, "robots": n, "fraction": fraction, "seed": seed, "kills": plan,
            "killed_ok": killed_ok, "formed": formed_at is not None and killed_ok and not res["died"],
            "formed_at": formed_at, "max_delta": res["max_delta"], "final_delta": res["final_delta"],
            "sim_time": res["sim_time"], "wall": round(wall, 1), "died": res["died"], "wedged": res["wedged"],
            "returncode": p.returncode, "load": [round(load0, 2), round(os.getloadavg()[0], 2)],
            "rtf": rtf, "duration": duration, "out": str(out.relative_to(ROOT))}


def formed_hold(t: float, delta: float, kills_done: bool, held: float | None,
                formed_at: float | None) -> tuple[float | None, float | None]:
    """One Δ sample of the no-ROS backends: (held since, formed at). Formed = Δ >= FORMED_DELTA held HOLD sim s
    after the last kill, the launcher's rule."""
    if not (kills_done and delta >= FORMED_DELTA):
        return None, formed_at
    held = t if held is None else held
    return held, (held if t - held >= HOLD else formed_at)


def run_kinematic(n: int, fraction: float, seed: int, duration: float, bodies_stay: bool = False) -> dict:
    """The same kill plan in the kinematic world (sim/kinematic.py: the same Controller, no DDS, no pybullet):
    a random target and scatter per seed, as test/sim/test_sim_kinematic.py; the launcher's measurement
    tolerances (0.1 m, half the expected spacing over the survivors). bodies_stay: a killed robot's body stays
    where it stopped, an obstacle to the others' rays and bodies, as in the pybullet world (the kinematic
    world's own remove() takes it away)."""
    import math

    from collabots_ros.metrics.formation import ordering_factor
    from collabots_ros.sim.kinematic import Disc, KinematicSwarm, scatter
    rng = np.random.default_rng(seed)
    target = Disc(float(rng.uniform(-1.2, 1.2)), float(rng.uniform(-1.2, 1.2)), 0.35)
    sw = KinematicSwarm(scatter(n, rng, 2.5, 0.08, [Disc(target.x, target.y, target.r + 0.5)]), target, seed=seed)
    plan = kill_plan(n, fraction, seed, duration)
    pending = sorted(plan, key=lambda k: k[1])
    last_kill = max((t for _, t in plan), default=0.0)
    held, formed_at, best, c0 = None, None, 0.0, time.process_time()
    while sw.t < duration and formed_at is None:
        sw.step()
        while pending and sw.t >= pending[0][1]:
            rid = pending.pop(0)[0]
            if bodies_stay:
                sw.stop(rid)
            else:
                sw.remove(rid)
        if round(sw.t * 10) % 5:
            continue  # the launcher samples ground truth at a few Hz too
        alive = sw.running()
        xy = sw.bodies.pose[alive, :2]
        d = ordering_factor(xy, (target.x, target.y), sw.true_ring_radius(), 0.1, 0.5 * 2 * math.pi / len(xy))
        best = max(best, d)
        held, formed_at = formed_hold(sw.t, d, sw.t >= last_kill and not pending, held, formed_at)
    return {"scenario": "kinematic-bodies-stay" if bodies_stay else "kinematic", "robots": n, "fraction": fraction, "seed": seed, "kills": plan,
            "killed_ok": True, "formed": formed_at is not None, "formed_at": formed_at, "max_delta": best,
            "final_delta": best, "sim_time": sw.t, "wall": round(time.process_time() - c0, 1), "died": [],
            "wedged": [], "returncode": 0, "load": [round(os.getloadavg()[0], 2)] * 2, "rtf": 0.0,
            "duration": duration}


def harness_scenario(path: str, seed: int):
    """The scenario with its seed set to the run's (the seed draws the start headings)."""
    import yaml

    from collabots_ros.sim.scenario import Scenario
    d = yaml.safe_load(Path(path).read_text())
    d["seed"] = int(seed)
    return Scenario.from_dict(d, source=f"{Path(path).name} (seed {seed})")


def run_harness(path: str, fraction: float, seed: int, duration: float, progress: bool = False) -> dict:
    """The same kill plan in the pybullet World without ROS (sim/assembly_harness.py: the real Controller per
    robot, layer 5 off, comm_range 1.5 m as config/robot.yaml; no DDS, no processes): a killed robot's
    controller stops and its body stays where the world brakes it (AssemblyHarness.stop), as with a killed
    process. Δ from ground truth with the launcher's tolerances (0.1 m, half the expected spacing over the
    survivors), sampled every 0.5 sim s; *wall s* is CPU s."""
    import math

    from collabots_ros.behaviour.chirp import TargetEstimate
    from collabots_ros.behaviour.layers.steering import ring_radius
    from collabots_ros.behaviour.params import BehaviourParams
    from collabots_ros.metrics.formation import ordering_factor
    from collabots_ros.sim.assembly_harness import AssemblyHarness, HarnessParams
    sc = harness_scenario(path, seed)
    n = sc.robots.count
    tgt = sc.targets[0]
    ring = ring_radius(TargetEstimate(tgt.center[0], tgt.center[1], tgt.radius, 0.0), BehaviourParams())
    plan = kill_plan(n, fraction, seed, duration)
    pending = sorted(plan, key=lambda k: k[1])
    last_kill = max((t for _, t in plan), default=0.0)
    held, formed_at, best, c0 = None, None, 0.0, time.process_time()
    load0 = os.getloadavg()[0]
    with AssemblyHarness(sc, assemble=False, seed=seed, params=HarnessParams(comm_range=1.5)) as h:
        next_sample = 0.0
        while h.t < duration and formed_at is None:
            h.tick()
            while pending and h.t >= pending[0][1]:
                h.stop(pending.pop(0)[0])
            if h.t + 1e-9 < next_sample:
                continue
            next_sample += 0.5
            alive = sorted(h.controllers)
            xy = np.array([h.world.ground_truth(rid)[:2] for rid in alive])
            d = ordering_factor(xy, tgt.center, ring, 0.1, 0.5 * 2 * math.pi / len(xy))
            best = max(best, d)
            if progress and round(h.t * 2) % 40 == 0:
                print(f"    sim {h.t:5.1f} s  Δ {d:.2f}", flush=True)
            held, formed_at = formed_hold(h.t, d, h.t >= last_kill and not pending, held, formed_at)
        t_end = h.t
    return {"scenario": f"harness-{Path(path).stem}", "robots": n, "fraction": fraction, "seed": seed,
            "kills": plan, "killed_ok": True, "formed": formed_at is not None, "formed_at": formed_at,
            "max_delta": best, "final_delta": best, "sim_time": t_end, "wall": round(time.process_time() - c0, 1),
            "died": [], "wedged": [], "returncode": 0, "load": [round(load0, 2), round(os.getloadavg()[0], 2)],
            "rtf": 0.0, "duration": duration}


def latest(runs: list[dict]) -> list[dict]:
    """A later run of the same scenario, robot count, fraction and seed replaces an earlier one (a re-run
    after a change of code supersedes the old figure instead of being pooled with it)."""
    keep: dict[tuple, dict] = {}
    for r in runs:
        keep[(r["scenario"], r["robots"], r["fraction"], r["seed"])] = r
    return list(keep.values())


def render(runs: list[dict]) -> str:
    runs = latest(runs)
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault((r["scenario"], r["robots"], r["fraction"]), []).append(r)
    loads = [x for r in runs for x in r["load"]]
    lines = ["### Fault tolerance: robots killed at random (bench/bench_faults.py)", "",
             ("Scenarios `default` and `perimeter8`: real processes (`swarm --until-formed --kill ID@T`), pybullet "
             "world, one process per robot. `kinematic`: the same Controller in sim/kinematic.py (12 robots, a "
             "random target per seed in a 5 x 5 m arena; its *wall s* is CPU s); `kinematic-bodies-stay`: the same, "
             "a killed robot's body left where it stopped, as in the pybullet world (docs/behaviour.md, 'Fault "
             "tolerance'). `harness-perimeter8`: the pybullet World without ROS (sim/assembly_harness.py, the real "
             "Controller per robot, layer 5 off, comm_range 1.5 m), a killed robot's controller stopped and its body "
             "left where the world brakes it; its *wall s* is CPU s. *code*: the commit a row measured (a9dcea6: "
             "before the ring layer's detour round dead robots). "
             f"{platform.platform()}, {os.cpu_count()} cores, {platform.python_version()}; load average "
             f"over the runs {min(loads, default=0):.1f}-{max(loads, default=0):.1f}. Ids and times are random "
             "(seeded per run); kill times are uniform in (5, duration / 2) sim s. *Formed* = Δ >= 0.8 over "
             "the survivors held 3 sim s, after the last kill."), "",
             "| scenario | robots | killed | run cap sim s | runs | formed | rate | formation sim s (median, range) | best Δ of the others | code |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for (sc, n, frac), rs in sorted(groups.items()):
        ok = [r for r in rs if r["formed"]]
        ts = [r["formed_at"] for r in ok]
        tt = f"{statistics.median(ts):.1f} ({min(ts):.1f}-{max(ts):.1f})" if ts else "-"
        other = ", ".join(f"{r['max_delta']:.2f}" for r in rs if not r["formed"]) or "-"
        k = len(rs[0]["kills"])
        code = ", ".join(sorted({r.get("commit", "a9dcea6") for r in rs}))  # runs before commits were recorded: a9dcea6
        lines.append(f"| {sc} | {n} | {k} ({frac:.0%}) | {rs[0]['duration']:.0f} | {len(rs)} | {len(ok)} | {len(ok) / len(rs):.2f} | {tt} | {other} | {code} |")
    lines += ["", "Runs (seed: kills id@sim s -> formed at, best Δ, sim s, wall s, load):", ""]
    for r in sorted(runs, key=lambda r: (r["scenario"], r["fraction"], r["seed"])):
        kills = " ".join(f"{i}@{t}" for i, t in r["kills"]) or "none"
        extra = ((f", real-time factor {r['rtf']:g} asked" if r.get("rtf") else "")
                 + (f", died {r['died']}" if r["died"] else "") + (f", wedged {r['wedged']}" if r["wedged"] else ""))
        lines.append(f"- {r['scenario']} {r['fraction']:.0%} seed {r['seed']}: {kills} -> "
                     f"{'formed at ' + format(r['formed_at'], '.1f') if r['formed'] else 'NOT formed'}, "
                     f"best Δ {r['max_delta']:.2f}, {r['sim_time']:.0f} sim s, {r['wall']:.0f} wall s, "
                     f"load {r['load'][0]:.1f}-{r['load'][1]:.1f}{extra}")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", nargs="+", default=["default", "test/data/perimeter8.yaml"],
                    help="scenario names or YAML paths [default test/data/perimeter8.yaml]")
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.1, 0.25, 0.4])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--duration", type=float, default=120.0, help="sim s at most per run [120]")
    ap.add_argument("--real-time-factor", type=float, default=1.0, help="world speed [1.0]")
    ap.add_argument("--runs", default=str(RUNS), help="JSON-lines file the runs are appended to")
    ap.add_argument("--doc", default=str(DOC), help="the table written from the runs file [docs/_bench_faults.md]")
    ap.add_argument("--render", action="store_true", help="only write the table from the recorded runs")
    ap.add_argument("--kinematic", type=int, default=0, metavar="N",
                    help="run N robots in the kinematic world instead of real processes (a quick first table)")
    ap.add_argument("--bodies-stay", action="store_true",
                    help="kinematic: a killed robot's body stays in the world (as in pybullet)")
    ap.add_argument("--harness", action="store_true",
                    help="the pybullet World without ROS (sim/assembly_harness.py) instead of real processes")
    ap.add_argument("--no-record", action="store_true", help="print the runs only; neither the runs file nor the doc")
    ap.add_argument("--fresh", action="store_true", help="forget the recorded runs first")
    a = ap.parse_args()
    runs_file = Path(a.runs)
    if a.fresh and runs_file.exists():
        runs_file.unlink()
    code = commit(code=("collabots_ros", "config", "msg_defs", "bench/bench_faults.py"))
    if not a.render:
        scenarios = ["kinematic"] if a.kinematic else a.scenario
        runs_file.parent.mkdir(parents=True, exist_ok=True)
        for name in scenarios:
            if a.kinematic:
                path = name
            elif name.endswith(".yaml"):
                path = name if Path(name).is_absolute() or not (ROOT / name).exists() else str(ROOT / name)
            else:
                path = str(ROOT / "config" / "scenarios" / f"{name}.yaml")
            n = a.kinematic or load_scenario(path).robots.count
            for frac in a.fractions:
                for seed in a.seeds:
                    print(f"{Path(path).stem} {frac:.0%} seed {seed}: kills {kill_plan(n, frac, seed, a.duration)} "
                          f"(load {os.getloadavg()[0]:.1f}) ...", flush=True)
                    if a.kinematic:
                        r = run_kinematic(n, frac, seed, a.duration, a.bodies_stay)
                    elif a.harness:
                        r = run_harness(path, frac, seed, a.duration)
                    else:
                        r = run_one(path, n, frac, seed, a.duration, a.real_time_factor)
                    r["commit"] = code
                    outcome = f"formed at {r['formed_at']:.1f}" if r["formed"] else "NOT formed"
                    print(f"  -> {outcome}, best Δ "
                          f"{r['max_delta']:.2f}, {r['sim_time']:.0f} sim s in {r['wall']:.0f} wall s", flush=True)
                    if not a.no_record:
                        with runs_file.open("a") as f:
                            f.write(json.dumps(r) + "\n")
    if a.no_record:
        return 0
    runs = [json.loads(s) for s in runs_file.read_text().splitlines() if s.strip()] if runs_file.exists() else []
    Path(a.doc).write_text(render(runs))
    print(render(runs))
    print(f"wrote {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
