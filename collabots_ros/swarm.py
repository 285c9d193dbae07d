"""The swarm launcher: the world and N robot processes, as `ros2 run` would start them, plus the
experiment's measurement. There is no controller in here: it starts, watches, measures and stops.

    swarm --scenario default --robots 12 --duration 150
    swarm --demo                     # the README's main job

A swarm split over hosts (one domain; see docs/deployment.md):

    swarm --world-only  --network --domain-id 7 --discovery-server start=10.0.0.1:11811
    swarm --robots-only --network --domain-id 7 --discovery-server 10.0.0.1:11811 --ids 0-9
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.behaviour.perception import Layer
from collabots_ros.config_paths import find_config, find_scenario
from collabots_ros.processes import (
    DomainLease,
    ProcessGroup,
    apply_dds_env,
    discovery_server_cmd,
    free_udp_port,
    isolated_env,
)

PACKAGE = "collabots_ros"
LAYER_NAMES = tuple(layer.name.lower() for layer in Layer)  # avoid, wander, guided, ... as in the Layer enum


class UsageError(Exception):
    pass


def executable(name: str) -> list[str]:
    """The program as ros2 run would find it (<prefix>/lib/collabots_ros/<name>), else this Python."""
    exe = Path(sys.prefix) / "lib" / PACKAGE / name
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    module = {"robot": "collabots_ros.nodes.robot", "world": "collabots_ros.nodes.world",
              "record": "collabots_ros.nodes.recorder", "markers": "collabots_ros.nodes.markers",
              "swarm": "collabots_ros.swarm"}[name]
    return [sys.executable, "-m", module]


# wall s a restarted robot process gets to import, match its peers and publish before it is watched again
RESTART_GRACE = 20.0
RECORD_GRACE = 0.5  # wall s the recorder gets for the last messages in flight before their senders stop


def build_parser() -> argparse.ArgumentParser:
    """swarm's options (the launch file's arguments are made from these: collabots_ros/launch_plan.py)."""
    from collabots_ros.cli import VerbParser  # a bad argument: one line, exit 2
    ap = VerbParser(prog="swarm", description="Run a collabots_ros swarm scenario headless.")
    ap.add_argument("--scenario", default="default", help="scenario name or YAML path [default]")
    ap.add_argument("--robots", type=int, default=0, help="robot count; 0 = the scenario's [0]")
    ap.add_argument("--duration", type=float, default=None,
                    help="sim seconds to run at most [150; 120 with --demo]")
    ap.add_argument("--real-time-factor", type=float, default=0.0,
                    help="world speed, sim s per wall s; 0 = as fast as the machine allows [0]")
    ap.add_argument("--seed", type=int, default=1, help="seed for the robots and sensor noise [1]")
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
    ap.add_argument("--nodes-per-process", type=int, default=0,
                    help="robot nodes sharing one process (one DDS participant); 0 = chosen from the robot "
                    "count and the cores (default_nodes_per_process) [0]")
    ap.add_argument("--stagger", type=float, default=0.15, help="wall seconds between robot starts [0.15]")
    ap.add_argument("--until-formed", action="store_true",
                    help="stop once the ordering factor has reached --target-ordering")
    ap.add_argument("--until-reached", type=int, default=0, metavar="K",
                    help="stop once K robots have reached the target area (centre within the ring's radius "
                    "+ its radial tolerance of the target's centre) and hold no link; 0 = off [0]")
    ap.add_argument("--target-ordering", type=float, default=0.8,
                    help="ordering factor that counts as 'perimeter formed' [0.8]")
    ap.add_argument("--hold", type=float, default=3.0, help="sim s the target ordering must hold [3]")
    ap.add_argument("--kill", action="append", default=[], metavar="ID@T",
                    help="kill robot ID's process at sim time T (fault-tolerance runs; repeatable)")
    ap.add_argument("--record", default=None, metavar="PATH", help="record the run to an MCAP bag")
    ap.add_argument("--record-exclude", action="append", default=[], metavar="PATTERN",
                    help="topics (globs) not to record, e.g. '/robot_*/proximity' (repeatable)")
    ap.add_argument("--no-markers", action="store_true",
                    help="do not start the markers node (/swarm/markers for RViz and Foxglove)")
    ap.add_argument("--out", default="out/swarm", help="directory for logs, series, plot [out/swarm]")
    ap.add_argument("--progress", type=float, default=5.0, help="sim s between progress lines [5]")
    ap.add_argument("--demo", action="store_true", help="the default demo (see README)")
    ap.add_argument("--wedged-after", type=float, default=5.0,
                    help="sim s without a RobotState after which a live robot process counts as wedged [5]")
    ap.add_argument("--lockstep-timeout", type=float, default=30.0,
                    help="lockstep: wall s the world waits for a live robot's answer before the run ends with that "
                    "robot reported wedged [30]")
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
    hosts.add_argument("--world-timeout", type=float, default=20.0,
                       help="--robots-only: wall s without the world's clock, once heard, that end the run [20]")
    return ap


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    a = build_parser().parse_args(argv)
    if a.robots < 0 or a.robots > 1024:
        raise UsageError(f"--robots must be in 0..1024 (got {a.robots})")
    if a.duration is None:
        a.duration = 120.0 if a.demo else 150.0
    if not a.duration > 0:
        raise UsageError(f"--duration must be > 0 (got {a.duration})")
    if a.real_time_factor < 0:
        raise UsageError(f"--real-time-factor must be >= 0 (got {a.real_time_factor})")
    if a.nodes_per_process < 0:
        raise UsageError(f"--nodes-per-process must be >= 0 (got {a.nodes_per_process})")
    from collabots_ros.processes import DOMAIN_MAX, DOMAIN_MIN
    if a.domain_id is not None and not DOMAIN_MIN <= a.domain_id <= DOMAIN_MAX + 100:
        raise UsageError(f"--domain-id must be in {DOMAIN_MIN}..{DOMAIN_MAX + 100} (got {a.domain_id})")
    if not (a.stagger >= 0 and math.isfinite(a.stagger)):
        raise UsageError(f"--stagger must be a finite number >= 0 (got {a.stagger})")
    if not (math.isfinite(a.duration) and math.isfinite(a.real_time_factor)):
        raise UsageError("--duration and --real-time-factor must be finite")
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {a.out}: exists and is not a directory")
    if not a.lockstep_timeout >= 1.0:
        raise UsageError(f"--lockstep-timeout must be >= 1 wall s (got {a.lockstep_timeout})")
    if a.until_reached < 0:
        raise UsageError(f"--until-reached must be >= 0 (got {a.until_reached})")
    if not 0 < a.target_ordering <= 1:
        raise UsageError(f"--target-ordering must be in (0, 1] (got {a.target_ordering})")
    for p in a.robot_param:
        if ":=" not in p:
            raise UsageError(f"--robot-param wants NAME:=VALUE (got {p!r})")
    kills = []
    for k in a.kill:
        try:
            rid, t = k.split("@")
            kills.append((int(rid), float(t)))
        except ValueError:
            raise UsageError(f"--kill wants ID@SIMTIME, e.g. 3@40 (got {k!r})") from None
    a.kills = kills
    a.ids = parse_ids(a.ids) if a.ids is not None else None
    if a.ids is not None and not a.robots_only:
        raise UsageError("--ids goes with --robots-only")
    if (a.world_only or a.robots_only or a.measure_only) and a.domain_id is None:
        raise UsageError("--world-only/--robots-only/--measure-only need --domain-id (every part must join the "
                         "same domain)")
    if a.measure_only and (a.kills or a.restart_wedged or a.record):
        raise UsageError("--measure-only starts no process: --kill, --restart-wedged and --record go with the "
                         "processes' launcher")
    a.ds_listen, a.ds_address = parse_discovery_server(a.discovery_server)
    if a.world_only and a.kills:
        raise UsageError("--world-only runs no robots to --kill")
    if a.restart_wedged and not a.free_running:
        raise UsageError("--restart-wedged needs --free-running: in lockstep a silent robot stops the world's clock "
                         "and the run ends after --lockstep-timeout wall s (docs/lockstep.md)")
    if a.demo:
        a.until_formed = True
    return a


PROCESSES_PER_CORE = 6  # robot processes per core before they share: each costs a participant and an executor


def default_nodes_per_process(robots: int, cores: int | None = None) -> int:
    """One robot per process up to PROCESSES_PER_CORE x cores processes (12 on 2 cores), then as few
    robots per process as keep the process count there (docs/benchmarks.md, swarm scaling)."""
    budget = PROCESSES_PER_CORE * max(1, cores if cores is not None else (os.cpu_count() or 1))
    return max(1, math.ceil(robots / budget))


def parse_ids(text: str) -> list[int]:
    """'0-9' or '0,2,5-7' -> sorted robot ids."""
    ids: set[int] = set()
    try:
        for part in filter(None, (x.strip() for x in text.split(","))):
            lo, _, hi = part.partition("-")
            lo_i, hi_i = int(lo), int(hi) if hi else int(lo)
            if lo_i < 0 or hi_i < lo_i:
                raise ValueError
            ids.update(range(lo_i, hi_i + 1))
    except ValueError:
        raise UsageError(f"--ids wants ids or ranges like 0-9 or 0,2,5-7 (got {text!r})") from None
    if not ids:
        raise UsageError(f"--ids names no robot (got {text!r})")
    return sorted(ids)


def parse_discovery_server(spec: str | None) -> tuple[str | None, str | None]:
    """(address to start a server on or None, address the participants use or None)."""
    if spec is None:
        return None, None
    if spec == "start":
        return "127.0.0.1:0", None  # port chosen at start
    start = spec.startswith("start=")
    addr = spec[len("start="):] if start else spec
    host, _, port = addr.rpartition(":")
    try:
        ok = bool(host) and 0 < int(port) < 65536 and len(host.split(".")) == 4 and \
            all(0 <= int(o) <= 255 for o in host.split("."))
    except ValueError:
        ok = False
    if not ok:
        raise UsageError(f"--discovery-server wants IP:PORT, 'start' or 'start=IP:PORT' (got {spec!r})")
    return (addr, addr) if start else (None, addr)


def strict_json(value):
    """value with every NaN and infinity as None: result.json is standard JSON (null, not Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


@dataclass
class RunResult:
    scenario: str
    robots: int
    seed: int
    sim_time: float
    wall_time: float
    formed: bool
    formed_at: float | None
    first_on_target: float | None
    final_delta: float
    max_delta: float
    died: list[str]
    learned: dict
    final_positions: dict
    final_layers: dict
    series_csv: str
    plot_png: str | None
    bag: str | None
    arena_png: str | None = None
    wedged: list[int] = field(default_factory=list)  # robots whose process was alive but silent
    pheromone_png: str | None = None  # the union of every deposit heard, at the end (viz/pheromone_map.py)
    reached: dict = field(default_factory=dict)  # robot id -> sim s it first reached the target area
    controller: str = "paper"  # the controller plug-in (docs/behaviours.md)
    pattern: dict | None = None  # its metric (metrics/patterns.py): value, threshold, reached, ...
    pattern_png: str | None = None  # that metric beside the ordering factor, over time
    controller_errors: list[str] = field(default_factory=list)  # plug-in failures, one line each (robot stopped)
    measurement_rejected: dict = field(default_factory=dict)  # reason -> inputs the measurement refused


class Swarm:
    def __init__(self, a: argparse.Namespace):
        self.a = a
        from collabots_ros.sim.scenario import load_scenario
        self.scenario_path = find_scenario(a.scenario)
        # the robot count against the scenario, before any process starts (ScenarioError: one line, exit 2)
        self.scenario = load_scenario(self.scenario_path).with_robots(a.robots)
        self.n = self.scenario.robots.count
        if a.ids is not None and a.ids[-1] >= self.n:
            raise UsageError(f"--ids: robot {a.ids[-1]} does not exist (the run has {self.n} robots, 0..{self.n - 1})")
        self.ids = [] if a.world_only or a.measure_only else (a.ids if a.ids is not None else list(range(self.n)))
        if a.nodes_per_process == 0:
            a.nodes_per_process = default_nodes_per_process(len(self.ids))
        for rid, _ in a.kills:
            if rid not in self.ids:
                raise UsageError(f"--kill: robot {rid} is not run here (robots here: {self.ids})")
        if a.ds_listen:
            discovery_server_cmd("127.0.0.1", 1)  # FileNotFoundError now, a usage error, not mid-run
        self.world = None
        self.ds_child = None
        self.out = Path(a.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.procs = ProcessGroup(log_dir=self.out / "logs")
        self.robot_children: dict[int, object] = {}
        self.robot_cmds: dict[str, tuple[list[str], dict[str, str]]] = {}  # child name -> (cmd, env): restarts
        self.wedged: set[int] = set()
        self.restarted: dict[int, float] = {}  # robot -> wall time its process was last restarted
        self.stop_reason = ""
        self.reached: dict[int, float] = {}  # robot id -> sim s it first reached the target area
        self.stop_when = None  # an experiment's own end: callable(Measurement) -> reason, or None to go on
        self._signalled = 0
        self.kill_times: list[tuple[int, float]] = []
        # kills decided on a sample, for the loop to carry out: (robot, sim s, the lockstep period it answers last)
        self.kill_queue: list[tuple[int, float, int]] = []
        self.held_since: float | None = None  # --until-formed: since when Δ has held the target
        self.killed: set[int] = set()  # robots killed on purpose (--kill): the measurement leaves them out
        self.m_node = None  # the MeasureNode, once run() has made it
        self.pattern = None  # the plug-in's metric (metrics/patterns.PatternMeter), set in run()
        from collabots_ros.node_params import load_params_file
        from collabots_ros.behaviour.plugin import DEFAULT, PluginError, load_plugin, specs_of
        from collabots_ros.nodes.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
        # the controller plug-in, found before anything starts (not found: one line, exit 2)
        spec = a.controller or next((q.split(":=", 1)[1].strip() for q in reversed(a.robot_param)
                                     if q.split(":=", 1)[0].strip() == "controller"), DEFAULT)
        where, _, cls_name = spec.rpartition(":")
        if where.endswith(".py"):  # the robot processes find the file whatever their directory
            spec = f"{Path(where).expanduser().resolve()}:{cls_name}"
        try:
            self.plugin_cls = load_plugin(spec)
        except PluginError as e:
            raise UsageError(str(e)) from None
        self.controller = spec
        # the robots' parameters as robot 0 gets them: the measurement uses the same comm_range and ring
        self.robot_values = load_params_file(a.params_file or find_config("robot.yaml"), "/robot_0/robot",
                                             ROBOT_PARAMS + BEHAVIOUR_PARAMS + specs_of(self.plugin_cls),
                                             a.robot_param)
        # the robots' swarm key, if they have one: the measurement verifies what it takes as they do
        from collabots_ros.trust.swarm_key import SwarmKey, SwarmKeyError
        try:
            key_file = self.robot_values.get("swarm_key_file", "")
            self.swarm_key = SwarmKey.from_file(key_file) if key_file else None
        except SwarmKeyError as e:
            raise UsageError(f"swarm_key_file: {e}") from None
        # the desired ring, as the robots compute it (the markers node draws it, the measurement scores it)
        from collabots_ros.behaviour.chirp import TargetEstimate
        from collabots_ros.behaviour.layers import ring_radius
        from collabots_ros.behaviour.params import BehaviourParams
        t = self.scenario.targets[0]
        self.ring = ring_radius(TargetEstimate(t.center[0], t.center[1], t.radius, 0.0),
                                BehaviourParams.from_values(self.robot_values))

    def _robot_args(self) -> list[str]:
        params = self.a.params_file or str(find_config("robot.yaml"))
        arena = self.scenario.arena
        # the robots are given the map's extent (their topological map), nothing else of the scenario
        args = ["--params-file", params, "-p", f"seed:={self.a.seed}", "-p", f"arena_width:={arena.width}",
                "-p", f"arena_height:={arena.height}", "-p", f"lockstep:={'false' if self.a.free_running else 'true'}"]
        if self.a.controller:
            args += ["-p", f"controller:={self.controller}"]
        for p in self.a.robot_param:
            args += ["-p", p]
        return args

    def _markers_args(self) -> list[str]:
        # the onlooker draws the same ring, comm range and map as the robots use
        return ["--ros-args", "--params-file", str(find_config("markers.yaml")),
                "-p", f"scenario:={self.scenario_path}", "-p", f"perimeter_radius:={self.ring}",
                "-p", f"robot_radius:={self.robot_values['robot_radius']}",
                "-p", f"comm_range:={self.robot_values['comm_range']}",
                "-p", f"map_spacing:={self.robot_values['map_spacing']}",
                "-p", f"evaporation_period:={self.robot_values['evaporation_period']}"] + (
                    ["-p", f"swarm_key_file:={self.robot_values['swarm_key_file']}",  # it draws what verifies
                     "-p", f"swarm_key_window:={self.robot_values['swarm_key_window']}"] if self.swarm_key else [])

    def start(self, env: dict[str, str]) -> None:
        a = self.a
        if a.measure_only:
            return  # the others were started elsewhere (ros2 launch, launch/swarm.launch.py)
        if a.record:  # first, so that it is listening before the clock starts
            Path(a.record).parent.mkdir(parents=True, exist_ok=True)
            rec_env = dict(env, ROS_SUPER_CLIENT="TRUE") if env.get("ROS_DISCOVERY_SERVER") else env
            self.recorder = self.procs.start("record", self.record_command(), env=rec_env)
        if not a.robots_only:
            self.start_world(env)
        self.start_robots(env)
        self._write_pids()

    # --- the processes of a run, as commands (the launch file starts the same: collabots_ros/launch_plan.py) ---
    def record_command(self) -> list[str]:
        a = self.a
        return executable("record") + ["-o", a.record, *(x for pat in a.record_exclude for x in ("--exclude", pat))]

    def world_command(self) -> list[str]:
        a = self.a
        wparams = a.world_params_file or str(find_config("world.yaml"))
        cmd = executable("world") + [
            "--ros-args", "--params-file", wparams, "-p", f"scenario:={self.scenario_path}",
            "-p", f"robot_count:={self.n}", "-p", f"real_time_factor:={a.real_time_factor}",
            "-p", f"seed:={a.seed}", "-p", f"duration:={a.duration + 5.0}",
            "-p", f"wait_for_robots:={30.0 + 1.0 * self.n}",
            "-p", f"lockstep:={'false' if a.free_running else 'true'}", "-p", f"observers:={0 if a.free_running else 1}",
            "-p", f"control_rate:={self.robot_values['control_rate']}", "-p", f"start_timeout:={180.0 + 1.0 * self.n}",
            "-p", f"lockstep_timeout:={a.lockstep_timeout}",
            # the recorder and the markers node take every swarm topic: nothing recorded may be missed at the start
            "-p", f"listeners:={int(bool(a.record)) + int(not a.no_markers)}"]
        if self.swarm_key:  # a keyed swarm's world refuses run-time parameter changes too
            cmd += ["-p", f"swarm_key_file:={self.robot_values['swarm_key_file']}"]
        return cmd

    def markers_command(self) -> list[str]:
        return executable("markers") + self._markers_args()

    def robot_commands(self) -> list[tuple[str, list[int], list[str]]]:
        """(process name, its robot ids, its command) for every robot process of this host."""
        k = self.a.nodes_per_process
        out = []
        for lo in range(0, len(self.ids), k):
            group = self.ids[lo:lo + k]
            if k == 1:
                i = group[0]
                # the params file first: a later -p wins over it
                out.append((f"robot_{i}", group, executable("robot") + [
                    "--ros-args", *self._robot_args(), "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}"]))
            else:
                out.append((f"robots_{group[0]}-{group[-1]}", group, executable("robot") + [
                    "--ids", ",".join(map(str, group)), "--ros-args", *self._robot_args()]))
        return out

    def start_discovery_server(self) -> str | None:
        """Start this run's discovery server if asked; the address participants use (or None)."""
        a = self.a
        if a.ds_listen is None:
            return a.ds_address
        host, _, port = a.ds_listen.rpartition(":")
        port = int(port) or free_udp_port(host)
        self.ds_child = self.procs.start("discovery_server", discovery_server_cmd(host, port))
        time.sleep(0.5)  # let it bind before the first participant announces itself
        return f"{host}:{port}"

    def start_world(self, env: dict[str, str]) -> None:
        self.world = self.procs.start("world", self.world_command(), env=env)
        if not self.a.no_markers:
            self.procs.start("markers", self.markers_command(), env=env)

    def start_robots(self, env: dict[str, str]) -> None:
        for name, group, cmd in self.robot_commands():
            if self._signalled:
                break  # Ctrl-C while starting: start no more
            child = self.procs.start(name, cmd, env=env)
            self.robot_cmds[name] = (cmd, env)
            for i in group:
                self.robot_children[i] = child
            time.sleep(self.a.stagger)

    def _on_signal(self, signum, frame) -> None:
        # a flag, not an exception: a KeyboardInterrupt raised inside rclpy's wait can be swallowed
        self._signalled = signum

    @property
    def interrupted(self) -> int:
        """The signal (SIGINT, SIGTERM) that ended the last run early, 0 if none: a caller running several
        (the experiments) stops there instead of going on with the next run."""
        return int(self._signalled or 0)

    def run(self) -> RunResult:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from collabots_ros.behaviour.params import BehaviourParams
        from collabots_ros.nodes.measure import MeasureNode, Topology

        a = self.a
        lease = DomainLease(a.domain_id) if a.domain_id is None else None
        domain = lease.__enter__().domain_id if lease else a.domain_id
        ds = self.start_discovery_server()
        env = isolated_env(domain, network=a.network, discovery_server=ds)
        apply_dds_env(env)  # the measurement's own participant, before rclpy.init
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        target = self.scenario.targets[0]
        bp = BehaviourParams.from_values(self.robot_values)
        ring = self.ring
        metric = getattr(self.plugin_cls, "metric", None)
        if metric and metric != "ordering":
            from collabots_ros.metrics.patterns import PatternMeter
            self.pattern = PatternMeter(metric, arena=(self.scenario.arena.width, self.scenario.arena.height),
                                        targets=[(t.center[0], t.center[1], t.light.intensity)
                                                 for t in self.scenario.targets])
        topo = Topology(target.center[0], target.center[1], ring, tolerance_r=0.1,
                        tolerance_angle_frac=0.5, v_max=bp.max_speed)
        died: list[str] = []
        killed = self.killed  # the measurement excludes them as _on_sample adds them
        wall0 = time.monotonic()
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain, signal_handler_options=rclpy.SignalHandlerOptions.NO)
        from collabots_ros.core.pheromone import PheromoneParams
        from collabots_ros.node_params import dataclass_from
        from collabots_ros.core.topomap import TopologicalMap
        from collabots_ros.trust.neighbourhood import Limits
        arena = self.scenario.arena
        places = TopologicalMap.grid(0.0, 0.0, arena.width, arena.height,
                                     float(self.robot_values["map_spacing"])).n_places
        limits = Limits(max_robot_id=int(self.robot_values["max_robot_id"]),
                        position_limit=float(self.robot_values["position_limit"]))
        self.topo, self.target = topo, target
        node = MeasureNode(topo, a.target_ordering, exclude=killed, comm_range=self.robot_values["comm_range"],
                           pheromone=dataclass_from(PheromoneParams, self.robot_values), n_places=places,
                           limits=limits, lockstep=not a.free_running and not a.robots_only,
                           on_sample=self._on_sample, swarm_key=self.swarm_key,
                           key_window=float(self.robot_values["swarm_key_window"]), context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        m = self.m = node.m
        m.pattern = self.pattern
        self.m_node = node
        part = ("world only, " if a.world_only else "measurement only, " if a.measure_only else
                f"robots {_ids_text(self.ids)} here, " if a.robots_only else "")
        self.say(f"swarm: scenario {self.scenario.name}, {self.n} robots ({part}"
                 f"{math.ceil(len(self.ids) / a.nodes_per_process)} robot processes), domain {domain}, "
                 f"duration {a.duration:g} sim s, logs in {self.out / 'logs'}")
        self.say(f"       DDS: UDP only, {'every interface' if a.network else '127.0.0.1'}, "
                 f"{'discovery server ' + ds if ds else 'SIMPLE discovery'}")
        self.say(f"       desired topology: ring r={ring:.2f} m around ({target.center[0]:g}, "
                 f"{target.center[1]:g}); formed when ordering factor >= {a.target_ordering:g}")
        try:
            self.start(env)
            next_progress = 0.0
            clock_seen = None  # (sim time, wall time) the world's clock was last seen to move
            while not self._signalled and not self.stop_reason:
                ex.spin_once(timeout_sec=0.1)
                for c in self.procs.unexpected_exits():
                    c.expected_exit = True  # report once
                    if c is self.world and c.proc.returncode == 0:
                        # it ran its duration (duration + 5 sim s) before our samples got there: a loaded machine
                        self.stop_reason = "the world ended its run"
                        continue
                    if c is self.world and c.proc.returncode == 3 and (ids := _unanswered(c.log_tail(5))):
                        # lockstep: a live robot stopped answering; the world ended the run and named it
                        self.wedged.update(ids)
                        self.stop_reason = f"robots {sorted(ids)} stopped answering the world (lockstep)"
                        self.say("swarm: " + next(ln for ln in c.log_tail(5).splitlines() if "did not answer" in ln))
                        continue
                    died.append(f"{c.name} (exit {c.proc.returncode})")
                    # lockstep: the world must not wait for robots that are gone
                    node.leave([i for i, rc in self.robot_children.items() if rc is c and i not in killed])
                    self.say(f"swarm: {c.name} exited unexpectedly with code {c.proc.returncode}; "
                             f"the others go on. Last lines:\n{c.log_tail(5)}")
                    if c is self.world:
                        self.stop_reason = "the world exited"
                    if c is self.ds_child:
                        self.stop_reason = "the discovery server exited (is its port free?)"
                if self.stop_reason:
                    break
                # decided on a sample (_on_sample); in lockstep the robot answers that period first, so the
                # process is stopped once the world has moved past it
                while self.kill_queue and (a.free_running or a.robots_only or node.step_period > self.kill_queue[0][2]):
                    rid, t_kill, _ = self.kill_queue.pop(0)
                    child = self.robot_children[rid]
                    self.say(f"swarm: killing robot {rid} ({child.name}) at sim {t_kill:.1f} s")
                    self.procs.stop(child, sigint_wait=0.0, sigterm_wait=0.0)
                self._watch_wedged(m, killed)
                s = m.last
                if s is not None and s.t >= next_progress:
                    next_progress = s.t + a.progress
                    layers = m.layer_counts()
                    lc = " ".join(f"{name}={layers.get(k, 0)}" for k, name in enumerate(LAYER_NAMES))
                    alive = sum(c.alive() for c in {id(c): c for c in self.robot_children.values()}.values())
                    self.say(f"  sim {s.t:6.1f} s | rtf {m.rtf:4.2f} | robot procs {alive:2d} "
                             f"| Δ {s.delta:4.2f} | |V| {s.v_mag:.3f} m/s ({s.v_norm:.2f} of v_max) "
                             f"| speed {s.speed:.3f} | {lc}"
                             + (f" | wedged {sorted(self.wedged)}" if self.wedged else ""))
                if (a.robots_only or a.measure_only) and m.sim_time > 0:
                    now = time.monotonic()
                    if clock_seen is None or m.sim_time > clock_seen[0]:
                        clock_seen = (m.sim_time, now)
                    elif now - clock_seen[1] > a.world_timeout:
                        self.stop_reason = f"the world's clock stopped (nothing for {a.world_timeout:g} wall s)"
                if self.stop_reason:
                    break
            if self._signalled and not self.stop_reason:
                self.stop_reason = ("interrupted (SIGTERM)" if self._signalled == signal.SIGTERM
                                    else "interrupted (Ctrl-C)")
        except KeyboardInterrupt:
            self.stop_reason = "interrupted (Ctrl-C)"
        finally:
            self.say(f"swarm: stopping ({self.stop_reason}) ...")
            rec = getattr(self, "recorder", None)
            if rec is not None:
                # the last period's messages are reliable but still on their way to the recorder: give them
                # time before their senders stop, then stop the recorder last (nothing recorded is lost)
                time.sleep(RECORD_GRACE)
                self.procs.stop_all_but(rec)
            self.procs.stop_all()
            left = self.procs.alive()
            # rclpy/Fast DDS teardown can deadlock under load (seen with 40 robots): never let it hold
            # the results hostage; main() ends the process hard once the report is out
            teardown = threading.Thread(target=_teardown, args=(ex, node, ctx), daemon=True)
            teardown.start()
            teardown.join(5.0)
            if teardown.is_alive():
                self.say("swarm: rclpy shutdown did not finish within 5 s; leaving it behind")
            if lease:
                lease.__exit__(None, None, None)
            if left:
                died.append(f"left running: {[c.name for c in left]}")
        wall = time.monotonic() - wall0
        return self.finish(m, wall, died)

    def _on_sample(self, s) -> tuple[list[int], bool]:
        """The loop functions, on every ground-truth sample (in sample order: in lockstep the world waits for
        the answer, so the run stops and robots leave at the same sim time whatever the machine does): kills
        due, the stop rules. Returns the robots that leave the run now, and whether it ends."""
        a, m = self.a, self.m
        leave: list[int] = []
        for rid, t_kill in a.kills:
            if rid not in self.killed and s.t >= t_kill:
                self.killed.add(rid)
                self.kill_times.append((rid, s.t))
                self.kill_queue.append((rid, s.t, self.m_node.period))
                child = self.robot_children.get(rid)
                leave += [i for i, c in self.robot_children.items() if c is child] if child is not None else [rid]
        if not self.stop_reason:
            self.stop_reason = self._stop_rule(s, m)
        return leave, bool(self.stop_reason)

    def _stop_rule(self, s, m) -> str:
        a = self.a
        # a fault run stops at a perimeter of the survivors only: not before its last kill
        if a.until_formed and len(self.killed) >= len(a.kills):
            if s.delta >= a.target_ordering:
                self.held_since = s.t if self.held_since is None else self.held_since
                if s.t - self.held_since >= a.hold:
                    return f"perimeter formed (Δ >= {a.target_ordering:g})"
            else:
                self.held_since = None
        reach = self.ring + self.topo.tolerance_r
        for rid, xy in m.final_positions.items():
            if rid not in self.reached and math.dist(xy, self.target.center) <= reach:
                self.reached[rid] = s.t
        if a.until_reached and len(self.reached) >= a.until_reached:
            # a robot carried there in a chain has not arrived until the chain let it go (its RobotState's links)
            linked = {r for rid, links in m.pose_links.items() if links for r in (rid, *links)}
            if len(set(self.reached) - linked) >= a.until_reached:
                return f"{len(self.reached)} robots reached the target area"
        if s.t >= a.duration:
            return f"duration {a.duration:g} sim s reached"
        if self.stop_when is not None:
            return self.stop_when(m) or ""
        return ""

    def _watch_wedged(self, m, killed: set[int]) -> None:
        """A robot process alive but silent (no RobotState for wedged_after sim s): report each robot once, by
        id, and with --restart-wedged restart its process once per wedge (a process of several silent robots
        too), its log kept: the new process's lines follow a marker line in the same file."""
        a = self.a
        if m.sim_time <= a.wedged_after:
            return
        now = time.monotonic()
        live = [i for i in self.ids if i not in killed and self.robot_children[i].alive()
                and now - self.restarted.get(i, -math.inf) > RESTART_GRACE]
        silent = m.silent(live, a.wedged_after)
        for rid in silent:
            if rid not in self.wedged:
                child = self.robot_children[rid]
                self.wedged.add(rid)
                self.say(f"swarm: robot {rid} ({child.name}, pid {child.pid}) is alive but silent since sim "
                         f"{m.last_heard.get(rid, 0.0):.1f} s: wedged")
        if not a.restart_wedged:
            return
        for child in {id(self.robot_children[r]): self.robot_children[r] for r in silent}.values():
            group = sorted(i for i, c in self.robot_children.items() if c is child)
            self.say(f"swarm: restarting {child.name} (pid {child.pid}, robots {_ids_text(group)}); its log "
                     f"goes on in {child.log_path} after a restart line")
            self.procs.stop(child, sigint_wait=0.5, sigterm_wait=0.5)
            cmd, env = self.robot_cmds[child.name]
            fresh = self.procs.start(child.name, cmd, env=env, keep_log=(
                f"restarted by the launcher at sim {m.sim_time:.1f} s: pid {child.pid} (robots {_ids_text(group)}) "
                f"was alive but silent; exit {child.proc.returncode}; the new process follows"))
            for i in group:
                self.robot_children[i] = fresh
                self.restarted[i] = now
            self._write_pids()

    def _write_pids(self) -> None:
        """out/pids.json: each child's name and pid (a restarted robot process: the new one)."""
        # in start order: a restarted process's entry is the new one's
        atomic.write_text(self.out / "pids.json", json.dumps({c.name: c.pid for c in self.procs.children}))

    def finish(self, m, wall: float, died: list[str]) -> RunResult:
        from collabots_ros.report import plot_series, write_series
        csv = self.out / "series.csv"
        write_series(m.samples, csv)
        png = plot_series(m.samples, self.out / "ordering.png", title=f"{self.scenario.name}, "
                          f"{self.n} robots, seed {self.a.seed}")
        self.samples = m.samples
        self.measurement = m  # trajectories and the pheromone union, for experiments (cli/experiment/trails.py)
        last = m.last
        res = RunResult(scenario=self.scenario.name, robots=self.n, seed=self.a.seed,
                        sim_time=last.t if last else 0.0, wall_time=wall, formed=m.formed_at is not None,
                        formed_at=m.formed_at, first_on_target=m.first_on_target,
                        final_delta=last.delta if last else 0.0,
                        max_delta=max((s.delta for s in m.samples), default=0.0), died=died,
                        learned={str(k): v for k, v in sorted(m.learned_how.items())},
                        final_positions={str(k): [round(c, 3) for c in v] for k, v in sorted(m.final_positions.items())},
                        final_layers={str(k): v for k, v in sorted(m.layers.items())},
                        series_csv=str(csv), plot_png=str(png) if png else None, bag=self.a.record,
                        arena_png=self._arena_png(m), wedged=sorted(self.wedged),
                        pheromone_png=self._pheromone_png(m),
                        reached={str(k): round(v, 2) for k, v in sorted(self.reached.items())},
                        controller=self.controller, controller_errors=self._controller_errors(),
                        measurement_rejected=dict(sorted(self.m_node.rejected.items())) if self.m_node else {})
        if self.pattern is not None:
            from collabots_ros.report import plot_pattern
            res.pattern = dict(self.pattern.summary(), line=self.pattern.line())
            what = res.pattern["what"] + (f" [{res.pattern['unit']}]" if res.pattern["unit"] else "")
            if self.pattern.metric == "decision":
                what = "fraction favouring the best target area"
            png = plot_pattern(m.samples, self.pattern.series, self.out / "pattern.png", what,
                               None if self.pattern.metric == "decision" else res.pattern["threshold"],
                               title=f"{self.scenario.name}, {self.n} robots, seed {self.a.seed}: {self.pattern.metric}")
            res.pattern_png = str(png) if png else None
        atomic.write_text(self.out / "result.json", json.dumps(strict_json(asdict(res)), indent=2, allow_nan=False))
        return res

    def _controller_errors(self) -> list[str]:
        """The plug-in failures the robot processes logged (behaviour/plugin.Guarded), one line each."""
        import re
        out: list[str] = []
        for log in sorted((self.out / "logs").glob("robot*.log")):
            for m in re.finditer(r"controller \S+ failed on robot \d+ at sim [^\n]*?; robot stopped",
                                 log.read_text(errors="replace")):
                if m.group(0) not in out:  # the error line, and again in the robot's summary
                    out.append(m.group(0))
        return out

    def _arena_png(self, m) -> str | None:
        from collabots_ros.viz.arena import RunTrace, arena_picture
        from collabots_ros.viz.markers import scenario_markers
        trace = RunTrace(m.trajectories, self.kill_times, m.link_pairs, m.ever_linked)
        png = arena_picture(scenario_markers(self.scenario, self.ring), self.scenario.arena.width,
                            self.scenario.arena.height, trace, self.out / "arena.png",
                            title=f"{self.scenario.name}, {self.n} robots, seed {self.a.seed}")
        return str(png) if png else None

    def _pheromone_png(self, m) -> str | None:
        from collabots_ros.core.topomap import TopologicalMap
        from collabots_ros.viz.markers import scenario_markers
        from collabots_ros.viz.pheromone_map import pheromone_picture
        arena, prm = self.scenario.arena, m.pheromone.params
        if not len(m.pheromone):
            return None
        topomap = TopologicalMap.grid(0.0, 0.0, arena.width, arena.height, float(self.robot_values["map_spacing"]))
        png = pheromone_picture(scenario_markers(self.scenario, self.ring), arena.width, arena.height, topomap,
                                m.pheromone.as_dict(), prm.tau_min, prm.tau_max, self.out / "pheromone.png",
                                title=f"{self.scenario.name}, seed {self.a.seed}: pheromone of every deposit heard, "
                                      f"at {m.sim_time:.0f} s", closings=self.scenario.events)
        return str(png)

    def say(self, text: str) -> None:
        if not self.a.quiet:
            print(text, flush=True)


def _unanswered(log: str) -> set[int]:
    """The robots a lockstep world named when it ended the run ("robots [3, 7] did not answer period ...")."""
    import re
    m = re.search(r"robots \[([\d, ]*)\] did not answer", log)
    return {int(x) for x in m.group(1).split(",") if x.strip()} if m else set()


def _ids_text(ids: list[int]) -> str:
    runs: list[str] = []
    for i in ids:
        if runs and runs[-1].split("-")[-1] == str(i - 1):
            runs[-1] = f"{runs[-1].split('-')[0]}-{i}"
        else:
            runs.append(str(i))
    return ",".join(runs)


def _teardown(ex, node, ctx) -> None:
    import rclpy
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def report(res: RunResult, samples) -> str:
    from collabots_ros.metrics.formation import format_table, ordering_table
    lines = []
    if res.formed:
        lines.append(f"perimeter formed at sim {res.formed_at:.1f} s (first robot on the target area at "
                     f"{res.first_on_target:.1f} s)" if res.first_on_target is not None else
                     f"perimeter formed at sim {res.formed_at:.1f} s")
    else:
        lines.append(f"perimeter NOT formed within {res.sim_time:.1f} sim s (best ordering factor "
                     f"{res.max_delta:.2f})")
    lines.append(f"run: {res.sim_time:.1f} sim s in {res.wall_time:.1f} wall s")
    if samples:
        lines.append("ordering factor against |V| (|V| as a fraction of v_max, as the paper's scale):")
        lines.append(format_table(ordering_table((s.delta, s.v_norm) for s in samples)))
    lines.append(f"series: {res.series_csv}")
    if res.plot_png:
        lines.append(f"plot:   {res.plot_png}")
    if res.arena_png:
        lines.append(f"arena:  {res.arena_png}")
    if res.pheromone_png:
        lines.append(f"pheromone map: {res.pheromone_png}")
    if res.bag:
        lines.append(f"bag:    {res.bag}")
    if res.died:
        lines.append("died unexpectedly: " + ", ".join(res.died))
    if res.pattern:
        lines.append(f"{res.controller}: {res.pattern['line']}")
    if res.pattern_png:
        lines.append(f"pattern: {res.pattern_png}")
    for e in res.controller_errors:
        lines.append(f"failed: {e}")
    if res.wedged:
        lines.append("wedged (process alive, no RobotState): robots " + ", ".join(map(str, res.wedged)))
    return "\n".join(lines)


def prepare(argv: list[str] | None = None) -> Swarm | int:
    """The arguments and every input file checked, nothing started: the Swarm to run, or 2 after one line on
    stderr (or argparse's 0 for --help)."""
    from collabots_ros.node_params import ParameterError
    from collabots_ros.sim.scenario import ScenarioError
    try:
        a = parse_args(argv)
        if a.demo and a.record is None:
            a.record = str(Path(a.out) / "demo.mcap")
        return Swarm(a)
    except SystemExit as e:  # argparse: --help (0), a bad argument (2, its usage and message printed)
        return e.code if isinstance(e.code, int) else 2
    except (UsageError, ScenarioError, ParameterError, FileNotFoundError) as e:
        say_error(f"swarm: {e}")
        return 2
    except UnicodeDecodeError as e:
        say_error(f"swarm: a scenario or params file is not UTF-8 text ({e.reason} at byte {e.start})")
        return 2
    except OSError as e:  # --out not writable, a file that cannot be read
        say_error(f"swarm: {e.filename or ''}: {e.strerror}" if e.strerror else f"swarm: {e}")
        return 2


def say_error(text: str) -> None:
    from collabots_ros.cli import one_line
    print(one_line(text), file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    swarm = prepare(argv)
    if isinstance(swarm, int):
        return swarm
    res = swarm.run()
    print(report(res, swarm.samples), flush=True)
    if res.died or res.wedged or res.controller_errors:  # a robot stopped by its plug-in's failure: not a clean run
        return 1
    if swarm.stop_reason.startswith("interrupted"):
        return 130
    return 0


def run_main() -> int:
    """Console-script entry: ends the process hard after the report (see the teardown note in run())."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    run_main()
