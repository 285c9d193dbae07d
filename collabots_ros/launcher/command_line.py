"""`swarm`'s command line -> the run's configuration (launcher/config.RunConfig); the launch file's arguments
are made from this parser too (collabots_ros/launch_plan.py). Defaults: specs/launcher.py."""
from __future__ import annotations

import argparse
from dataclasses import fields

from collabots_ros.launcher.config import RunConfig, parse_ids, parse_kills
from collabots_ros.specs.launcher import DEFAULTS as D


def build_parser() -> argparse.ArgumentParser:
    """swarm's options (the launch file's arguments are made from these: collabots_ros/launch_plan.py)."""
    from collabots_ros.arguments import VerbParser  # a bad argument: one line, exit 2
    ap = VerbParser(prog="swarm", description="Run a collabots_ros swarm scenario headless.")
    ap.add_argument("--scenario", default=D["scenario"], help=f"scenario name or YAML path [{D['scenario']}]")
    ap.add_argument("--robots", type=int, default=D["robots"], help=f"robot count; 0 = the scenario's [{D['robots']}]")
    ap.add_argument("--scale-arena", action="store_true",
                    help="with --robots: the scenario's arena, obstacles, targets and start disc scaled by "
                    "sqrt(robots / its count), so the swarm keeps the scenario's density (docs/scaling.md)")
    ap.add_argument("--duration", type=float, default=None,
                    help=f"sim seconds to run at most [{D['duration']:g}; {D['demo_duration']:g} with --demo]")
    ap.add_argument("--real-time-factor", type=float, default=D["real_time_factor"],
                    help="world speed, sim s per wall s; 0 = as fast as the machine allows "
                    f"[{D['real_time_factor']:g}]")
    ap.add_argument("--seed", type=int, default=D["seed"], help=f"seed for the robots and sensor noise [{D['seed']}]")
    ap.add_argument("--physics", default=D["physics"], choices=("pybullet", "kinematic"),
                    help="the world's physics: pybullet (rigid bodies) or kinematic (level discs in numpy, for very "
                    f"large swarms; no gaps, slopes or links: docs/simulation.md) [{D['physics']}]")
    ap.add_argument("--free-running", action="store_true",
                    help="robots on sim-time timers instead of lockstep with the world (docs/lockstep.md): runs "
                    "then depend on the machine's speed and load")
    ap.add_argument("--params-file", default=None, help="ROS 2 params file for every robot "
                    "[config/robot.yaml]")
    ap.add_argument("--world-params-file", default=None, help="ROS 2 params file for the world "
                    "[config/world.yaml]")
    ap.add_argument("--controller", default=None, metavar="SPEC",
                    help="the robots' controller plug-in: a name (paper, dispersion, aggregation, flocking, "
                    "random_walk, majority, or an installed entry point), module:Class or file.py:Class; its "
                    "metric is measured and plotted (docs/behaviours.md) [paper]")
    ap.add_argument("--robot-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="one robot parameter for all robots (repeatable)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="ROS_DOMAIN_ID; default: a free one (flock-leased, 1..101)")
    ap.add_argument("--nodes-per-process", type=int, default=D["nodes_per_process"],
                    help="robot nodes sharing one process (one DDS participant); 0 = chosen from the robot "
                    f"count and the cores (default_nodes_per_process) [{D['nodes_per_process']}]")
    ap.add_argument("--stagger", type=float, default=D["stagger"],
                    help=f"wall seconds between robot starts [{D['stagger']:g}]")
    ap.add_argument("--until-formed", action="store_true",
                    help="stop once the ordering factor has reached --target-ordering")
    ap.add_argument("--until-reached", type=int, default=D["until_reached"], metavar="K",
                    help="stop once K robots have reached the target area (centre within the ring's radius "
                    f"+ its radial tolerance of the target's centre) and hold no link; 0 = off [{D['until_reached']}]")
    ap.add_argument("--target-ordering", type=float, default=D["target_ordering"],
                    help=f"ordering factor that counts as 'perimeter formed' [{D['target_ordering']:g}]")
    ap.add_argument("--hold", type=float, default=D["hold"],
                    help=f"sim s the target ordering must hold [{D['hold']:g}]")
    ap.add_argument("--kill", action="append", default=[], metavar="ID@T",
                    help="kill robot ID's process at sim time T (fault-tolerance runs; repeatable)")
    ap.add_argument("--record", default=None, metavar="PATH", help="record the run to an MCAP bag")
    ap.add_argument("--record-exclude", action="append", default=[], metavar="PATTERN",
                    help="topics (globs) not to record, e.g. '/robot_*/proximity' (repeatable)")
    ap.add_argument("--no-markers", action="store_true",
                    help="do not start the markers node (/swarm/markers for RViz and Foxglove)")
    ap.add_argument("--no-plots", action="store_true",
                    help="write no pictures (ordering.png, arena.png, pheromone.png, pattern.png): series.csv and "
                    "result.json only, about 1.7 CPU s less per run")
    ap.add_argument("--out", default=D["out"], help=f"directory for logs, series, plot [{D['out']}]")
    ap.add_argument("--progress", type=float, default=D["progress"],
                    help=f"sim s between progress lines [{D['progress']:g}]")
    ap.add_argument("--demo", action="store_true", help="the default demo (see README)")
    ap.add_argument("--wedged-after", type=float, default=D["wedged_after"],
                    help="sim s without a RobotState after which a live robot process counts as wedged "
                    f"[{D['wedged_after']:g}]")
    ap.add_argument("--lockstep-timeout", type=float, default=D["lockstep_timeout"],
                    help="lockstep: wall s the world waits for a live robot's answer before the run ends with that "
                    f"robot reported wedged [{D['lockstep_timeout']:g}]")
    ap.add_argument("--restart-wedged", action="store_true",
                    help="restart a wedged robot process (it is still reported, and the run exits 1)")
    ap.add_argument("--quiet", action="store_true")
    hosts = ap.add_argument_group("a swarm over several hosts (docs/deployment.md)")
    part = hosts.add_mutually_exclusive_group()
    part.add_argument("--world-only", action="store_true",
                      help="run the world (and the recorder, with --record) here, no robots")
    part.add_argument("--robots-only", action="store_true", help="run only the robots of --ids here, no world")
    part.add_argument("--measure-only", action="store_true",
                      help="run only the measurement here (in lockstep the world's observer), its stop rules and "
                      "results; the world, robots and markers run elsewhere (launch/swarm.launch.py starts them)")
    hosts.add_argument("--ids", default=None, metavar="LIST",
                       help="robot ids for --robots-only, e.g. 0-9 or 0,2,5-7 [all]")
    hosts.add_argument("--network", action="store_true",
                       help="DDS over every network interface (UDP), not 127.0.0.1 only")
    hosts.add_argument("--discovery-server", default=None, metavar="SPEC",
                       help="discover through a Fast DDS discovery server: IP:PORT of a running one, "
                       "'start' (one of this run's, on 127.0.0.1) or 'start=IP:PORT' (listening there)")
    hosts.add_argument("--world-timeout", type=float, default=D["world_timeout"],
                       help="--robots-only: wall s without the world's clock, once heard, that end the run "
                       f"[{D['world_timeout']:g}]")
    return ap


def parse_args(argv: list[str] | None) -> RunConfig:
    """The run's configuration from the command line, checked (UsageError, one line; argparse's SystemExit)."""
    a = build_parser().parse_args(argv)
    given = {f.name: getattr(a, f.name) for f in fields(RunConfig) if f.name not in ("kills", "ids")}
    config = RunConfig(**given)
    config.check_values()
    config.kills = parse_kills(a.kill)
    config.ids = parse_ids(a.ids) if a.ids is not None else None
    config.check_parts()
    return config
