"""`collabots experiment trails`: time until N/2 and all robots reach the target area, trails on vs off, and
each pheromone control off in turn, over several seeds of real swarm runs (one process per robot).

The runs are the launcher's (collabots_ros.launcher); arrival is measured from ground truth
(collabots_ros.metrics.arrival). Results are appended to <out>/results.json as each run ends, so an
interrupted experiment is resumed with the same command (--fresh starts over).
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.arguments import VerbParser
from collabots_ros.specs.launcher import DEFAULTS as LAUNCHER

HELP = "trails on/off and each pheromone control off: time until N/2 and all robots reach the target"

# condition -> robot parameters (README, "Parameters"); "on" is the defaults
CONDITIONS: dict[str, list[str]] = {
    "on": [],
    "off": ["trails:=false"],
    "no-evaporation": ["evaporation:=false"],
    "no-aging": ["aging:=false"],
    "no-limiting": ["limiting:=false"],
    "beta0": ["trail_beta:=0.0"],
}
DEFAULT_PLAN = "wall:on,off;closing:on,off,no-evaporation,no-aging,no-limiting,beta0"


def parse_plan(text: str) -> list[tuple[str, str]]:
    """'wall:on,off;closing:on' -> [(wall, on), (wall, off), (closing, on)]."""
    plan = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        scenario, sep, conds = part.partition(":")
        if not sep or not scenario or not conds:
            raise ValueError(f"--plan: {part!r} is not SCENARIO:COND,COND")
        for c in conds.split(","):
            if c not in CONDITIONS:
                raise ValueError(f"--plan: unknown condition {c!r} (known: {', '.join(CONDITIONS)})")
            plan.append((scenario, c))
    if not plan:
        raise ValueError("--plan is empty")
    return plan


def parse(argv: list[str]):
    ap = VerbParser(prog="collabots experiment trails",
                    description="Stigmergic navigation measured: time until N/2 and all robots reach the target "
                                "area, per scenario and condition, over seeds 1..N (docs/trails.md).")
    ap.add_argument("--plan", default=DEFAULT_PLAN,
                    help=f"SCENARIO:COND,...;... with conditions {', '.join(CONDITIONS)} [{DEFAULT_PLAN}]")
    ap.add_argument("--seeds", default="5", help="seeds 1..N, or A-B (e.g. to split one experiment over several "
                                                 "machines, each with its own --out) [5]")
    ap.add_argument("--duration", type=float, default=120.0, help="sim s per run at most [120]")
    ap.add_argument("--robots", type=int, default=0, help="robots per run (0 = the scenario's)")
    # handed to the launcher as they are, with its defaults
    for flag, kind, text in (
            ("--real-time-factor", float, "world speed; 0 = as fast as the machine allows (lockstep: the same runs at "
                                          "any speed) [{:g}]"),
            ("--nodes-per-process", int, "robot nodes per process (lockstep: the same runs whatever the packing); "
                                         "0 = the launcher's choice [{}]")):
        default = LAUNCHER[flag[2:].replace("-", "_")]
        ap.add_argument(flag, type=kind, default=default, help=text.format(default))
    ap.add_argument("--out", default="out/trails", help="runs, results.json, trails.png [out/trails]")
    ap.add_argument("--doc", default=None, help="also write the table (markdown) to this file")
    ap.add_argument("--fresh", action="store_true", help="forget the results of earlier runs in --out")
    ap.add_argument("--report-only", action="store_true", help="no runs: the table and plot of <out>/results.json")
    ap.add_argument("--merge", nargs="+", default=[], metavar="DIR",
                    help="first take the runs of these experiments' results.json into <out>'s (one experiment split "
                         "with --seeds A-B over several --out directories or machines)")
    a = ap.parse_args(argv)
    for opt, where in (("--out", a.out), ("--doc", getattr(a, "doc", None))):
        if where is not None and Path(where).exists() and (Path(where).is_dir()) == (opt == "--doc"):
            ap.error(f"{opt} {where!r}: " + ("is a directory" if opt == "--doc" else "exists and is not a directory"))
    try:
        a.plan = parse_plan(a.plan)
    except ValueError as e:
        ap.error(str(e))
    if a.nodes_per_process < 0:
        ap.error(f"--nodes-per-process must be >= 0 (got {a.nodes_per_process})")
    first, sep, last = a.seeds.partition("-")
    try:
        a.seed_range = range(int(first) if sep else 1, int(last if sep else first) + 1)
    except ValueError:
        ap.error(f"--seeds must be N or A-B (got {a.seeds!r})")
    if not a.seed_range or a.seed_range.start < 1:
        ap.error(f"--seeds must name seeds >= 1 (got {a.seeds!r})")
    if not (a.duration > 0 and math.isfinite(a.duration)):
        ap.error(f"--duration must be > 0 (got {a.duration})")
    return ap, a


class Interrupted(Exception):
    """A run ended early by SIGINT or SIGTERM."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = signum


def run_one(scenario: str, condition: str, seed: int, a) -> dict:
    """One swarm run; stops once every robot has reached the target area (or at --duration)."""
    from collabots_ros.metrics.arrival import arrival_times, half_and_all
    from collabots_ros.launcher.config import RunConfig
    from collabots_ros.launcher.run import Swarm
    out = Path(a.out) / scenario / condition / f"seed{seed}"
    sw = Swarm(RunConfig(scenario=scenario, seed=seed, duration=a.duration, robots=a.robots,
                         real_time_factor=a.real_time_factor, nodes_per_process=a.nodes_per_process, out=str(out),
                         quiet=True, no_markers=True, robot_param=list(CONDITIONS[condition])).checked())
    target = sw.scenario.targets[0]
    # the launcher keeps who reached the target area (LoopFunctions.reached, the rule of --until-reached)
    sw.loop.stop_when = lambda m: "every robot reached the target area" if len(sw.loop.reached) >= sw.n else None
    load0, cpu0, wall0 = os.getloadavg()[0], _children_cpu(), time.monotonic()
    res = sw.run()
    if sw.interrupted:
        raise Interrupted(sw.interrupted)
    m = sw.measurement
    arrivals = arrival_times(m.trajectories, target.center, sw.ring + m.topology.tolerance_r)
    half, every = half_and_all(arrivals, sw.n)
    return {"scenario": scenario, "condition": condition, "seed": seed, "robots": sw.n, "half": half, "all": every,
            "arrivals": {str(k): v for k, v in sorted(arrivals.items())}, "sim_time": res.sim_time,
            "wall_time": round(time.monotonic() - wall0, 1), "cpu_children": round(_children_cpu() - cpu0, 1),
            "rtf": m.rtf, "load_start": load0, "load_end": os.getloadavg()[0], "died": res.died,
            "pheromone_links": sum(1 for v in m.pheromone.as_dict().values() if v > m.pheromone.params.tau_min),
            "pheromone_png": res.pheromone_png, "arena_png": res.arena_png}


def _children_cpu() -> float:
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main(argv: list[str]) -> int:
    ap, a = parse(argv)
    from collabots_ros.config_paths import find_scenario
    from collabots_ros.sim.scenario import ScenarioError, load_scenario
    from collabots_ros.launcher.config import UsageError
    for scenario in sorted({s for s, _ in a.plan}):
        try:
            load_scenario(find_scenario(scenario))
        except (UsageError, ScenarioError, FileNotFoundError, ValueError) as e:
            ap.error(str(e))
    path = Path(a.out) / "results.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.error(f"--out {a.out!r}: {e.strerror}")
    runs = [] if a.fresh or not path.exists() else read_runs(ap, path)
    done = {(r["scenario"], r["condition"], r["seed"]) for r in runs}
    for other in a.merge:  # a run already here is kept; lockstep makes the same run the same anywhere
        for r in read_runs(ap, Path(other) / "results.json"):
            if (key := (r["scenario"], r["condition"], r["seed"])) not in done:
                runs.append(r)
                done.add(key)
    if a.merge:
        atomic.write_text(path, json.dumps(_meta(a) | {"runs": runs}, indent=1))
    # seed by seed, so that an interrupted experiment has every condition at the same number of seeds
    todo = [] if a.report_only else [(s, c, k) for k in a.seed_range for s, c in a.plan
                                     if (s, c, k) not in done]
    print(f"trails experiment: {len(todo)} runs to do ({len(done)} done in {path}), up to {a.duration:g} sim s each; "
          f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    for n, (s, c, k) in enumerate(todo, 1):
        print(f"[{n}/{len(todo)}] {s} {c} seed {k} ...", flush=True)
        try:
            r = run_one(s, c, k, a)
        except (UsageError, ScenarioError, FileNotFoundError, ValueError) as e:
            ap.error(str(e))
        except Interrupted as sig:
            # the cut-short run is not kept (a resumed experiment runs it again); the finished ones are
            print(f"trails experiment: stopped by signal {sig.signum} during {s} {c} seed {k}; {len(runs)} runs "
                  f"kept in {path} (run the same command again to go on)", file=sys.stderr, flush=True)
            return 128 + sig.signum
        runs.append(r)
        atomic.write_text(path, json.dumps(_meta(a) | {"runs": runs}, indent=1))
        fmt = lambda t: "-" if t is None else f"{t:.1f}"
        print(f"      N/2 at {fmt(r['half'])} s, all at {fmt(r['all'])} s ({r['sim_time']:.0f} sim s in "
              f"{r['wall_time']:.0f} wall s, load {r['load_end']:.1f})" + (f", died {r['died']}" if r["died"] else ""),
              flush=True)
    from collabots_ros.metrics.trails_report import ablation_table, trails_table
    from collabots_ros.viz.report import plot_trails
    wanted = {(s, c) for s, c in a.plan}
    mine = [r for r in runs if (r["scenario"], r["condition"]) in wanted and r["seed"] in a.seed_range]
    table = trails_table(mine, a.duration)
    if {c for _, c in wanted} - {"on", "off"} and "on" in {c for _, c in wanted}:  # controls switched off
        table += ("\n\nEach control against all on, seed by seed (lockstep: a seed gives one run, so a pair "
                  "differs by the condition only):\n\n" + ablation_table(mine, a.duration))
    print("\n" + table)
    png = plot_trails(mine, a.duration, Path(a.out) / "trails.png")
    print(f"\nresults: {path}\nplot: {png}")
    if a.doc:
        try:
            atomic.write_text(a.doc, table + "\n")
        except OSError as e:
            ap.error(f"--doc {a.doc!r}: {e.strerror}")
        print(f"table: {a.doc}")
    return 0


def read_runs(ap, path: Path) -> list[dict]:
    """The runs of an earlier <out>/results.json, to resume; one line and exit 2 if it is not one."""
    try:
        runs = json.loads(path.read_text(encoding="utf-8"))["runs"]
        if not isinstance(runs, list):
            raise TypeError("'runs' is not a list")
        for r in runs:
            _ = (r["scenario"], r["condition"], int(r["seed"]))
        return runs
    except OSError as e:
        ap.error(f"cannot read {path} to resume: {e.strerror}")
    except (ValueError, TypeError, KeyError, IndexError) as e:  # JSONDecodeError, UnicodeDecodeError are ValueErrors
        why = e.msg if isinstance(e, json.JSONDecodeError) else f"no {e}" if isinstance(e, KeyError) else str(e)
        ap.error(f"{path} is not a results file to resume ({why}); move it away or start over with --fresh")


def _meta(a) -> dict:
    return {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cores": os.cpu_count()},
            "duration": a.duration, "real_time_factor": a.real_time_factor}
