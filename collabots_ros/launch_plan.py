"""What `ros2 launch collabots_ros swarm.launch.py` starts: the same processes, with the same parameters and
transport, as `swarm` (docs/usage.md). Pure of launch: launch/swarm.launch.py turns this plan into actions,
and a test checks it where launch is not installed.

The launch arguments are `swarm`'s own options (names with underscores, defaults from swarm's parser, which
takes them from collabots_ros/specs/launcher.py), so there is no second list of defaults. The plan is
`swarm`'s own (collabots_ros/launcher/plan.py): its world, markers, recorder and robot commands, plus
`swarm --measure-only`, which runs the measurement (the world's observer in lockstep), the stop rules and the
results, and whose exit ends the launch.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

# launch argument -> swarm option; flags are "true"/"false" (markers is the inverse of --no-markers)
OPTIONS = {"robots": "--robots", "scenario": "--scenario", "seed": "--seed", "duration": "--duration",
           "real_time_factor": "--real-time-factor", "nodes_per_process": "--nodes-per-process",
           "controller": "--controller", "record": "--record", "out": "--out", "domain_id": "--domain-id",
           "free_running": "--free-running", "until_formed": "--until-formed", "markers": "--no-markers",
           "scale_arena": "--scale-arena", "physics": "--physics"}
FLAGS = {"free_running", "until_formed", "markers", "scale_arena"}
# not a swarm option: the DDS profile (UDP on 127.0.0.1 only, as swarm runs) or the caller's environment
UDP_ONLY = "udp_only"


@dataclass(frozen=True)
class LaunchArg:
    name: str
    default: str
    description: str


@dataclass(frozen=True)
class Process:
    name: str
    cmd: list[str]
    env: dict[str, str]


def launch_arguments() -> list[LaunchArg]:
    """Each launch argument with swarm's default and help text."""
    from collabots_ros.launcher.command_line import build_parser
    actions = {a.option_strings[0]: a for a in build_parser()._actions if a.option_strings}
    out = []
    for name, flag in OPTIONS.items():
        act = actions[flag]
        if name in FLAGS:
            default = "true" if (name == "markers") != bool(act.default) else "false"
        else:
            default = "" if act.default is None else str(act.default)
        out.append(LaunchArg(name, default, act.help or ""))
    out.append(LaunchArg(UDP_ONLY, "true", "DDS over UDP on 127.0.0.1 only, no shared memory, as swarm runs "
                                           "(false: the caller's DDS environment)"))
    return out


def swarm_argv(values: dict[str, str]) -> list[str]:
    """swarm's command line for these launch argument values (missing ones: swarm's defaults)."""
    argv: list[str] = []
    for name, flag in OPTIONS.items():
        v = values.get(name, "")
        if name in FLAGS:
            v = v or ("true" if name == "markers" else "false")
            on = v.strip().lower() in ("true", "1", "yes")
            if on != (name == "markers"):  # markers:=false -> --no-markers
                argv.append(flag)
        elif v != "":
            argv += [flag, v]
    return argv


def plan(values: dict[str, str], domain_id: int) -> list[Process]:
    """The processes of the run, in start order: recorder (with record), world, markers, robots, then the
    measurement. Raises launcher.config.UsageError (and the scenario's and parameters' own errors) for bad
    values."""
    from collabots_ros.launcher.command_line import parse_args
    from collabots_ros.launcher.plan import RunPlan
    from collabots_ros.processes import isolated_env
    values = dict(values, domain_id=str(domain_id))
    a = parse_args(swarm_argv(values))
    sw = RunPlan(a)
    udp_only = values.get(UDP_ONLY, "true").strip().lower() in ("true", "1", "yes")
    env = isolated_env(domain_id) if udp_only else dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    procs = []
    if a.record:
        procs.append(Process("record", sw.record_command(), env))
    procs.append(Process("world", sw.world_command(), env))
    if not a.no_markers:
        procs.append(Process("markers", sw.markers_command(), env))
    procs += [Process(name, cmd, env) for name, _, cmd in sw.robot_commands()]
    measure = [*swarm_command(), *swarm_argv({k: v for k, v in values.items() if k != "record"}), "--measure-only"]
    procs.append(Process("measure", measure, env))
    return procs


def swarm_command() -> list[str]:
    from collabots_ros.launcher.plan import executable
    return executable("swarm")
