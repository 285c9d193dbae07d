"""`collabots sim --controller SPEC`: a controller plug-in in the loop without ROS (sim/plugins.py), for
iterating on a behaviour in seconds; prints its metric per seed."""
from __future__ import annotations

import sys

from collabots_ros.arguments import VerbParser

HELP = "run a controller plug-in without ROS (kinematic or pybullet) and print its metric"


def main(argv: list[str]) -> int:
    ap = VerbParser(prog="collabots sim", description=HELP)
    ap.add_argument("--controller", required=True, help="a name, module:Class or file.py:Class")
    ap.add_argument("--scenario", default="open", help="scenario name or YAML path [open]")
    ap.add_argument("--duration", type=float, default=30.0, help="sim s [30]")
    ap.add_argument("--seeds", default="1", help="seeds, e.g. 1 or 1-3 [1]")
    ap.add_argument("--pybullet", action="store_true", help="the pybullet world instead of the kinematic one")
    ap.add_argument("--robot-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a robot parameter (the plug-in's own or the body's), repeatable")
    a = ap.parse_args(argv)
    import yaml

    from collabots_ros.behaviour.plugin import PluginError
    from collabots_ros.sim.plugins import PluginRun, scenario_named
    from collabots_ros.sim.scenario import ScenarioError
    try:
        lo, _, hi = a.seeds.partition("-")
        seeds = range(int(lo), int(hi or lo) + 1)
        values = {k.strip(): yaml.safe_load(v) for k, _, v in (p.partition(":=") for p in a.robot_param)}
        scenario = scenario_named(a.scenario)
        for seed in seeds:
            run = PluginRun(a.controller, scenario, seed=seed, pybullet=a.pybullet, values=values)
            try:
                s = run.run(a.duration)
            finally:
                run.close()
            print(f"seed {seed}: {run.meter.line()}; threshold {s['threshold']:g}: "
                  f"{'reached' if s['reached'] else 'NOT reached'}" + (f"; {len(s['errors'])} robots failed" if s['errors'] else ""))
    except (PluginError, ScenarioError, FileNotFoundError, ValueError) as e:
        print(f"collabots sim: {e}", file=sys.stderr)
        return 2
    return 0
