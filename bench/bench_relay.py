"""Chirp relay suppression in the pybullet harness (the robots' own controllers, no ROS): relay_suppress 0
(the default: every robot relays every call at once) against --suppress (3), same scenario and seed side by side.

Per run: when the perimeter formed (ordering factor >= 0.8), the final ordering factor, how many robots
know a target at the end, own calls, relays sent and relays suppressed. Writes bench/data/relay_runs.jsonl
and docs/_bench_relay.md.

    .venv/bin/python -m bench.bench_relay                                    # default, perimeter8, bench40
    .venv/bin/python -m bench.bench_relay --scenarios bench40 --seeds 1 2 --duration 150
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, machine
from bench import bench_swarm

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.layers.steering import ring_radius
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.metrics.formation import ordering_factor
from collabots_ros.sim.assembly_harness import AssemblyHarness, HarnessParams
from collabots_ros.sim.scenario import ScenarioError, load_scenario

RUNS = ROOT / "bench" / "data" / "relay_runs.jsonl"
DOC = ROOT / "docs" / "_bench_relay.md"


def scenario(name: str, tmp: Path):
    """A scenario file or name, with :N for N robots (as the world's robot_count); bench<N> is bench_swarm's
    constant-density arena with N robots."""
    name, _, count = name.partition(":")
    if name.startswith("bench") and name[5:].isdigit():
        return load_scenario(str(bench_swarm.scenario_for(int(name[5:]), tmp / f"{name}.yaml")))
    sc = load_scenario(str(ROOT / "config" / "scenarios" / f"{name}.yaml") if "/" not in name else str(ROOT / name))
    if count:
        if not count.isdigit() or int(count) < 1 or sc.robots.start is None:
            raise ScenarioError(f"{name}: cannot run {count!r} robots (a count >= 1, in a scenario with robots.start)")
        sc = dataclasses.replace(sc, robots=dataclasses.replace(sc.robots, count=int(count), positions=None))
    return sc


def run(sc, label: str, seed: int, suppress: int, duration: float) -> dict:
    bp = BehaviourParams(relay_suppress=suppress)
    tg = sc.targets[0]
    radius = ring_radius(TargetEstimate(*tg.center, tg.radius, 0.0), bp)
    formed, d, last, t0 = None, 0.0, -10.0, time.process_time()
    with AssemblyHarness(sc, assemble=False, seed=seed, params=HarnessParams(), behaviour=bp) as h:
        while h.t < duration:
            h.tick()
            if h.t - last >= 1.0:
                last = h.t
                xy = np.array([h.world.ground_truth(r)[:2] for r in h.world.robot_ids])
                d = ordering_factor(xy, tg.center, radius, 0.1, 0.5 * 2 * math.pi / len(xy))
                if d >= 0.8 and formed is None:
                    formed = round(h.t, 1)
        cs = list(h.controllers.values())
        return {"scenario": label, "robots": len(cs), "seed": seed, "suppress": suppress, "duration": duration,
                "formed": formed, "final_delta": round(float(d), 3),
                "know_target": sum(c.memory.target is not None for c in cs),
                "own": sum(c.relay.seq for c in cs), "relayed": sum(c.relay.relayed for c in cs),
                "suppressed": sum(c.relay.suppressed for c in cs), "cpu_s": round(time.process_time() - t0, 1)}


def write(rows: list[dict], doc: Path, load: tuple[float, float, float]) -> str:
    lines = ["## Chirp relay suppression (bench/bench_relay.py)", "",
             (f"Machine: {machine()}; load {load[0]:.1f} at the start (the harness is one process and "
              "deterministic: the figures below do not depend on the load). Pybullet harness with the robots' own "
              "controllers, no ROS; each seed runs with relay_suppress 0 (the default: every robot relays every call "
              "at once) and with relay_suppress 3, back-off 0.3 s. formed = first sim s with ordering factor "
              ">= 0.8; know = robots with a target estimate at the end."), "",
             "| scenario | robots | seed | formed: all relay / suppressed | final Δ | know | own calls "
             "| relays: all / suppressed | ratio |", "|---|---|---|---|---|---|---|---|---|"]
    by: dict[tuple, dict[int, dict]] = {}
    for r in rows:
        by.setdefault((r["scenario"], r["seed"], r["duration"]), {})[0 if r["suppress"] == 0 else 1] = r
    ratios: dict[str, list[float]] = {}
    for (label, seed, _), pair in sorted(by.items()):
        if 0 not in pair or 1 not in pair:
            continue
        a, b = pair[0], pair[1]
        ratio = a["relayed"] / b["relayed"] if b["relayed"] else math.nan
        ratios.setdefault(label, []).append(ratio)
        fmt = lambda v: "-" if v is None else f"{v:g}"  # noqa: E731
        lines.append(f"| {label} | {a['robots']} | {seed} | {fmt(a['formed'])} / {fmt(b['formed'])} | "
                     f"{a['final_delta']:.2f} / {b['final_delta']:.2f} | {a['know_target']} / {b['know_target']} | "
                     f"{a['own']} / {b['own']} | {a['relayed']} / {b['relayed']} | {ratio:.2f} |")
    lines.append("")
    for label, rs in ratios.items():
        lines.append(f"- {label}: relays all / suppressed, median {statistics.median(rs):.2f} ({min(rs):.2f}-"
                     f"{max(rs):.2f}) over {len(rs)} seeds")
    doc.write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["default", "default:20", "test/data/perimeter8.yaml", "bench40"],
                    help="names or files; NAME:N runs N robots; bench<N> is bench_swarm's arena")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--duration", type=float, default=120.0, help="sim s per run [120]")
    ap.add_argument("--suppress", type=int, default=3, help="relay_suppress of the runs set against 0 [3]")
    ap.add_argument("--runs", default=str(RUNS))
    ap.add_argument("--doc", default=str(DOC))
    a = ap.parse_args()
    if a.duration <= 0 or a.suppress < 1:
        ap.error("--duration must be > 0 and --suppress >= 1")
    load = os.getloadavg()
    runs = Path(a.runs)
    rows = [json.loads(ln) for ln in runs.read_text().splitlines() if ln.strip()] if runs.exists() else []
    with tempfile.TemporaryDirectory(prefix="bench-relay-") as tmp:
        for name in a.scenarios:
            try:
                sc = scenario(name, Path(tmp))
            except ScenarioError as e:
                ap.error(str(e))
            label = Path(name.partition(":")[0]).stem + (f" ({sc.robots.count} robots)" if ":" in name else "")
            for seed in a.seeds:
                for suppress in (0, a.suppress):
                    rows = [r for r in rows if (r["scenario"], r["seed"], r["suppress"], r["duration"])
                            != (label, seed, suppress, a.duration)]
                    r = run(sc, label, seed, suppress, a.duration)
                    print(json.dumps(r), flush=True)
                    rows.append(r)
                    runs.parent.mkdir(parents=True, exist_ok=True)
                    runs.write_text("".join(json.dumps(x) + "\n" for x in rows))
    print(write(rows, Path(a.doc), load))
    return 0


if __name__ == "__main__":
    sys.exit(main())
