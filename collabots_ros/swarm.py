"""The swarm launcher: the world and N robot processes, as `ros2 run` would start them, plus the
experiment's measurement. There is no controller in here: it starts, watches, measures and stops.

    swarm --scenario default --robots 12 --duration 150
    swarm --demo                     # the README's main job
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
from dataclasses import asdict, dataclass
from pathlib import Path

from collabots_ros.config_paths import find_config, find_scenario
from collabots_ros.processes import DDS_ENV_KEYS, DomainLease, ProcessGroup, isolated_env

PACKAGE = "collabots_ros"
LAYER_NAMES = ("avoid", "wander", "guided", "congregate", "perimeter", "assembly")


class UsageError(Exception):
    pass


def executable(name: str) -> list[str]:
    """The program as ros2 run would find it (<prefix>/lib/collabots_ros/<name>), else this Python."""
    exe = Path(sys.prefix) / "lib" / PACKAGE / name
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    module = {"robot": "collabots_ros.nodes.robot", "world": "collabots_ros.nodes.world",
              "record": "collabots_ros.nodes.recorder"}[name]
    return [sys.executable, "-m", module]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="swarm", description="Run a collabots_ros swarm scenario headless.")
    ap.add_argument("--scenario", default="default", help="scenario name or YAML path [default]")
    ap.add_argument("--robots", type=int, default=0, help="robot count; 0 = the scenario's [0]")
    ap.add_argument("--duration", type=float, default=None,
                    help="sim seconds to run at most [150; 120 with --demo]")
    ap.add_argument("--real-time-factor", type=float, default=0.0,
                    help="world speed, sim s per wall s; 0 = as fast as the machine allows [0]")
    ap.add_argument("--seed", type=int, default=1, help="seed for the robots and sensor noise [1]")
    ap.add_argument("--params-file", default=None, help="ROS 2 params file for every robot "
                    "[config/robot.yaml]")
    ap.add_argument("--world-params-file", default=None, help="ROS 2 params file for the world "
                    "[config/world.yaml]")
    ap.add_argument("--robot-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="one robot parameter for all robots (repeatable)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="ROS_DOMAIN_ID; default: a free one (flock-leased, 1..101)")
    ap.add_argument("--nodes-per-process", type=int, default=1,
                    help="robot nodes sharing one process (one DDS participant) [1]")
    ap.add_argument("--stagger", type=float, default=0.15, help="wall seconds between robot starts [0.15]")
    ap.add_argument("--until-formed", action="store_true",
                    help="stop once the ordering factor has reached --target-ordering")
    ap.add_argument("--target-ordering", type=float, default=0.8,
                    help="ordering factor that counts as 'perimeter formed' [0.8]")
    ap.add_argument("--hold", type=float, default=3.0, help="sim s the target ordering must hold [3]")
    ap.add_argument("--kill", action="append", default=[], metavar="ID@T",
                    help="kill robot ID's process at sim time T (fault-tolerance runs; repeatable)")
    ap.add_argument("--record", default=None, metavar="PATH", help="record the run to an MCAP bag")
    ap.add_argument("--record-exclude", action="append", default=[], metavar="PATTERN",
                    help="topics (globs) not to record, e.g. '/robot_*/proximity' (repeatable)")
    ap.add_argument("--out", default="out/swarm", help="directory for logs, series, plot [out/swarm]")
    ap.add_argument("--progress", type=float, default=5.0, help="sim s between progress lines [5]")
    ap.add_argument("--demo", action="store_true", help="the default demo (see README)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    if a.robots < 0 or a.robots > 500:
        raise UsageError(f"--robots must be in 0..500 (got {a.robots})")
    if a.duration is None:
        a.duration = 120.0 if a.demo else 150.0
    if not a.duration > 0:
        raise UsageError(f"--duration must be > 0 (got {a.duration})")
    if a.real_time_factor < 0:
        raise UsageError(f"--real-time-factor must be >= 0 (got {a.real_time_factor})")
    if a.nodes_per_process < 1:
        raise UsageError(f"--nodes-per-process must be >= 1 (got {a.nodes_per_process})")
    if a.domain_id is not None and not 0 <= a.domain_id <= 232:
        raise UsageError(f"--domain-id must be in 0..232 (got {a.domain_id})")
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
    if a.demo:
        a.until_formed = True
    return a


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


class Swarm:
    def __init__(self, a: argparse.Namespace):
        self.a = a
        from collabots_ros.sim.scenario import load_scenario
        self.scenario_path = find_scenario(a.scenario)
        self.scenario = load_scenario(self.scenario_path)
        self.n = a.robots or self.scenario.robots.count
        self.out = Path(a.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.procs = ProcessGroup(log_dir=self.out / "logs")
        self.robot_children: dict[int, object] = {}
        self.stop_reason = ""
        self._signalled = 0

    def robot_param(self, name: str, default):
        """A robot parameter as the robots get it: the last --robot-param override, else the params file
        (the measurement uses the same comm_range and ring as the robots)."""
        import yaml
        for p in reversed(self.a.robot_param):
            key, _, value = p.partition(":=")
            if key.strip() == name:
                return type(default)(yaml.safe_load(value))
        path = self.a.params_file or str(find_config("robot.yaml"))
        try:
            doc = yaml.safe_load(Path(path).read_text()) or {}
            for section in doc.values():
                v = (section or {}).get("ros__parameters", {}).get(name)
                if v is not None:
                    return type(default)(v)
        except (OSError, yaml.YAMLError, AttributeError, ValueError):
            pass
        return default

    def _robot_args(self) -> list[str]:
        params = self.a.params_file or str(find_config("robot.yaml"))
        arena = self.scenario.arena
        # the robots are given the map's extent (their topological map), nothing else of the scenario
        args = ["--params-file", params, "-p", f"seed:={self.a.seed}", "-p", f"arena_width:={arena.width}",
                "-p", f"arena_height:={arena.height}"]
        for p in self.a.robot_param:
            args += ["-p", p]
        return args

    def start(self, env: dict[str, str]) -> None:
        a = self.a
        if a.record:  # first, so that it is listening before the clock starts
            Path(a.record).parent.mkdir(parents=True, exist_ok=True)
            excl = [x for pat in a.record_exclude for x in ("--exclude", pat)]
            self.recorder = self.procs.start("record", executable("record") + ["-o", a.record, *excl], env=env)
        wparams = a.world_params_file or str(find_config("world.yaml"))
        world_cmd = executable("world") + [
            "--ros-args", "--params-file", wparams, "-p", f"scenario:={self.scenario_path}",
            "-p", f"robot_count:={self.n}", "-p", f"real_time_factor:={a.real_time_factor}",
            "-p", f"seed:={a.seed}", "-p", f"duration:={a.duration + 5.0}",
            "-p", f"wait_for_robots:={30.0 + 1.0 * self.n}"]
        self.world = self.procs.start("world", world_cmd, env=env)
        ids = list(range(self.n))
        k = a.nodes_per_process
        for lo in range(0, self.n, k):
            if self._signalled:
                break  # Ctrl-C while starting: start no more
            group = ids[lo:lo + k]
            if k == 1:
                i = group[0]
                # the params file first: a later -p wins over it
                cmd = executable("robot") + ["--ros-args", *self._robot_args(), "-p", f"robot_id:={i}",
                                             "-r", f"__ns:=/robot_{i}"]
                name = f"robot_{i}"
            else:
                cmd = executable("robot") + ["--ids", ",".join(map(str, group)), "--ros-args",
                                             *self._robot_args()]
                name = f"robots_{group[0]}-{group[-1]}"
            child = self.procs.start(name, cmd, env=env)
            for i in group:
                self.robot_children[i] = child
            time.sleep(a.stagger)
        (self.out / "pids.json").write_text(json.dumps({c.name: c.pid for c in self.procs.children}))

    def _on_signal(self, signum, frame) -> None:
        # a flag, not an exception: a KeyboardInterrupt raised inside rclpy's wait can be swallowed
        self._signalled = signum

    def run(self) -> RunResult:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from collabots_ros.behaviour.params import BehaviourParams
        from collabots_ros.nodes.measure import MeasureNode, Topology
        from collabots_ros.sim.physics import WorldParams

        a = self.a
        lease = DomainLease(a.domain_id) if a.domain_id is None else None
        domain = lease.__enter__().domain_id if lease else a.domain_id
        env = isolated_env(domain)
        os.environ.update({k: env[k] for k in DDS_ENV_KEYS})
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        target = self.scenario.targets[0]
        bp = BehaviourParams()
        radius = self.robot_param("perimeter_radius", -1.0)
        ring = radius if radius > 0 else (target.radius + self.robot_param("robot_radius", bp.robot_radius)
                                          + self.robot_param("ring_margin", bp.ring_margin))
        topo = Topology(target.center[0], target.center[1], ring, tolerance_r=0.1,
                        tolerance_angle_frac=0.5, v_max=self.robot_param("max_speed", bp.max_speed))
        died: list[str] = []
        killed: set[int] = set()
        wall0 = time.monotonic()
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain, signal_handler_options=rclpy.SignalHandlerOptions.NO)
        node = MeasureNode(topo, a.target_ordering, exclude=killed, comm_range=self.robot_param("comm_range", 1.5),
                           context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        m = node.m
        self.say(f"swarm: scenario {self.scenario.name}, {self.n} robots "
                 f"({math.ceil(self.n / a.nodes_per_process)} robot processes), domain {domain}, "
                 f"duration {a.duration:g} sim s, logs in {self.out / 'logs'}")
        self.say(f"       desired topology: ring r={ring:.2f} m around ({target.center[0]:g}, "
                 f"{target.center[1]:g}); formed when ordering factor >= {a.target_ordering:g}")
        try:
            self.start(env)
            next_progress = 0.0
            held_since = None
            while not self._signalled:
                ex.spin_once(timeout_sec=0.1)
                for c in self.procs.unexpected_exits():
                    c.expected_exit = True  # report once
                    died.append(f"{c.name} (exit {c.proc.returncode})")
                    self.say(f"swarm: {c.name} exited unexpectedly with code {c.proc.returncode}; "
                             f"the others go on. Last lines:\n{c.log_tail(5)}")
                    if c is self.world:
                        self.stop_reason = "the world exited"
                if self.stop_reason:
                    break
                for rid, t_kill in a.kills:
                    if rid not in killed and m.sim_time >= t_kill:
                        killed.add(rid)
                        child = self.robot_children[rid]
                        self.say(f"swarm: killing robot {rid} ({child.name}) at sim {m.sim_time:.1f} s")
                        self.procs.stop(child, sigint_wait=0.0, sigterm_wait=0.0)
                s = m.last
                if s is not None and s.t >= next_progress:
                    next_progress = s.t + a.progress
                    layers = m.layer_counts()
                    lc = " ".join(f"{name}={layers.get(k, 0)}" for k, name in enumerate(LAYER_NAMES))
                    alive = sum(c.alive() for c in {id(c): c for c in self.robot_children.values()}.values())
                    self.say(f"  sim {s.t:6.1f} s | rtf {m.rtf:4.2f} | robot procs {alive:2d} "
                             f"| Δ {s.delta:4.2f} | |V| {s.v_mag:.3f} m/s ({s.v_norm:.2f} of v_max) "
                             f"| speed {s.speed:.3f} | {lc}")
                if s is not None and a.until_formed:
                    if s.delta >= a.target_ordering:
                        held_since = s.t if held_since is None else held_since
                        if s.t - held_since >= a.hold:
                            self.stop_reason = f"perimeter formed (Δ >= {a.target_ordering:g})"
                    else:
                        held_since = None
                if s is not None and s.t >= a.duration:
                    self.stop_reason = f"duration {a.duration:g} sim s reached"
                if self.stop_reason:
                    break
            if self._signalled:
                self.stop_reason = ("interrupted (SIGTERM)" if self._signalled == signal.SIGTERM
                                    else "interrupted (Ctrl-C)")
        except KeyboardInterrupt:
            self.stop_reason = "interrupted (Ctrl-C)"
        finally:
            self.say(f"swarm: stopping ({self.stop_reason}) ...")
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

    def finish(self, m, wall: float, died: list[str]) -> RunResult:
        from collabots_ros.report import write_series, plot_series
        csv = self.out / "series.csv"
        write_series(m.samples, csv)
        png = plot_series(m.samples, self.out / "ordering.png", title=f"{self.scenario.name}, "
                          f"{self.n} robots, seed {self.a.seed}")
        self.samples = m.samples
        last = m.last
        res = RunResult(scenario=self.scenario.name, robots=self.n, seed=self.a.seed,
                        sim_time=last.t if last else 0.0, wall_time=wall, formed=m.formed_at is not None,
                        formed_at=m.formed_at, first_on_target=m.first_on_target,
                        final_delta=last.delta if last else 0.0,
                        max_delta=max((s.delta for s in m.samples), default=0.0), died=died,
                        learned={str(k): v for k, v in sorted(m.learned_how.items())},
                        final_positions={str(k): [round(c, 3) for c in v] for k, v in sorted(m.final_positions.items())},
                        final_layers={str(k): v for k, v in sorted(m.layers.items())},
                        series_csv=str(csv), plot_png=str(png) if png else None, bag=self.a.record)
        (self.out / "result.json").write_text(json.dumps(strict_json(asdict(res)), indent=2, allow_nan=False))
        return res

    def say(self, text: str) -> None:
        if not self.a.quiet:
            print(text, flush=True)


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
    if res.bag:
        lines.append(f"bag:    {res.bag}")
    if res.died:
        lines.append("died unexpectedly: " + ", ".join(res.died))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from collabots_ros.sim.scenario import ScenarioError
    try:
        a = parse_args(argv)
        if a.demo and a.record is None:
            a.record = str(Path(a.out) / "demo.mcap")
        swarm = Swarm(a)
    except (UsageError, ScenarioError, FileNotFoundError) as e:
        print(f"swarm: {e}", file=sys.stderr)
        return 2
    res = swarm.run()
    print(report(res, swarm.samples), flush=True)
    if res.died:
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
