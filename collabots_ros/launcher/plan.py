"""What a run starts, as commands, pure of rclpy: the scenario and the robots' parameters read and checked before
any process starts, then the recorder's, world's, markers' and robots' command lines (`swarm` starts them:
launcher/children.py; `ros2 launch` starts the same: collabots_ros/launch_plan.py)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import yaml

from collabots_ros import atomic
from collabots_ros.config_paths import PACKAGE, find_config, find_scenario
from collabots_ros.launcher.config import RunConfig, UsageError, default_nodes_per_process
from collabots_ros.processes import discovery_server_cmd


def executable(name: str) -> list[str]:
    """The program as ros2 run would find it (<prefix>/lib/collabots_ros/<name>), else this Python."""
    exe = Path(sys.prefix) / "lib" / PACKAGE / name
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    module = {"robot": "collabots_ros.nodes.robot", "world": "collabots_ros.nodes.world",
              "record": "collabots_ros.nodes.recorder", "markers": "collabots_ros.nodes.markers",
              "swarm": "collabots_ros.swarm"}[name]
    return [sys.executable, "-m", module]


class RunPlan:
    """The run's inputs, checked (UsageError, ScenarioError, ParameterError, OSError: one line, exit 2), and the
    commands of its processes."""

    def __init__(self, config: RunConfig):
        a = self.config = config
        from collabots_ros.sim.backends import refusal
        from collabots_ros.sim.scenario import Scenario, load_scenario, scaled_scenario_dict
        self.scenario_path = find_scenario(a.scenario)
        # the robot count against the scenario (scaled first, with --scale-arena), before any process starts
        # (ScenarioError: one line, exit 2)
        self.scenario = load_scenario(self.scenario_path)
        scaled = None
        if a.scale_arena and a.robots:  # every node reads the scaled file, written to out/ below
            scaled = scaled_scenario_dict(yaml.safe_load(Path(self.scenario_path).read_text()),
                                          Path(self.scenario_path).name, a.robots)
            self.scenario = Scenario.from_dict(scaled, Path(self.scenario_path).name)  # placement checked in there
        else:
            self.scenario = self.scenario.with_robots(a.robots)
        if reason := refusal(a.physics, self.scenario):
            raise UsageError(reason)
        self.n = self.scenario.robots.count
        if a.ids is not None and a.ids[-1] >= self.n:
            raise UsageError(f"--ids: robot {a.ids[-1]} does not exist (the run has {self.n} robots, 0..{self.n - 1})")
        self.ids = [] if a.world_only or a.measure_only else (a.ids if a.ids is not None else list(range(self.n)))
        self.nodes_per_process = a.nodes_per_process or default_nodes_per_process(len(self.ids))
        for rid, _ in a.kills:
            if rid not in self.ids:
                raise UsageError(f"--kill: robot {rid} is not run here (robots here: {self.ids})")
        # what the recorder will take: a pattern it would refuse is said before any process starts
        from collabots_ros.bag import BagError
        from collabots_ros.bag.topics import TopicFilter
        try:
            self.recorded = TopicFilter(exclude=tuple(a.record_exclude))
        except BagError as e:
            raise UsageError(f"--record-exclude: {e}") from None
        if a.ds_listen:
            discovery_server_cmd("127.0.0.1", 1)  # FileNotFoundError now, a usage error, not mid-run
        # the output folder and its logs/ first: an --out that cannot be written is said before the inputs are read
        self.out = Path(a.out)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "logs").mkdir(parents=True, exist_ok=True)
        if scaled is not None:
            self.scenario_path = str(self.out / "scenario.yaml")
            atomic.write_text(Path(self.scenario_path), yaml.safe_dump(scaled, sort_keys=False))
            self.scenario = load_scenario(self.scenario_path)
        self._robots()

    def _robots(self) -> None:
        """The controller plug-in, the robots' parameters as robot 0 gets them, their swarm key and their ring."""
        a = self.config
        from collabots_ros.behaviour.plugin import DEFAULT, PluginError, load_plugin, specs_of
        from collabots_ros.param_spec import load_params_file
        from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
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
        from collabots_ros.behaviour.layers.steering import ring_radius
        from collabots_ros.behaviour.params import BehaviourParams
        t = self.scenario.targets[0]
        self.ring = ring_radius(TargetEstimate(t.center[0], t.center[1], t.radius, 0.0),
                                BehaviourParams.from_values(self.robot_values))

    def _robot_args(self) -> list[str]:
        a = self.config
        params = a.params_file or str(find_config("robot.yaml"))
        arena = self.scenario.arena
        # the robots are given the map's extent (their topological map), nothing else of the scenario
        args = ["--params-file", params, "-p", f"seed:={a.seed}", "-p", f"arena_width:={arena.width}",
                "-p", f"arena_height:={arena.height}", "-p", f"lockstep:={'false' if a.free_running else 'true'}"]
        if a.controller:
            args += ["-p", f"controller:={self.controller}"]
        for p in a.robot_param:
            args += ["-p", p]
        return args

    def _markers_args(self) -> list[str]:
        # the onlooker draws the same ring, comm range and map as the robots use
        v = self.robot_values
        return ["--ros-args", "--params-file", str(find_config("markers.yaml")),
                "-p", f"scenario:={self.scenario_path}", "-p", f"perimeter_radius:={self.ring}",
                "-p", f"robot_radius:={v['robot_radius']}", "-p", f"comm_range:={v['comm_range']}",
                "-p", f"map_spacing:={v['map_spacing']}",
                "-p", f"evaporation_period:={v['evaporation_period']}"] + (
                    ["-p", f"swarm_key_file:={v['swarm_key_file']}",  # it draws what verifies
                     "-p", f"swarm_key_window:={v['swarm_key_window']}"] if self.swarm_key else [])

    def record_command(self) -> list[str]:
        a = self.config
        return executable("record") + ["-o", a.record, *(x for pat in a.record_exclude for x in ("--exclude", pat))]

    def listeners(self) -> tuple[int, int]:
        """The processes besides the robots that take every swarm topic, and those that take the ground truth:
        the markers node takes all; the recorder those its --record-exclude leaves it (a recorder that leaves out
        one swarm topic is not waited for on any: the robots' writers count one number of readers each)."""
        from collabots_ros import wire
        a = self.config
        markers, rec = int(not a.no_markers), self.recorded
        return (markers + int(bool(a.record) and all(rec.matches(t) for t in wire.TOPICS)),
                markers + int(bool(a.record) and rec.matches("/world/ground_truth")))

    def world_command(self) -> list[str]:
        a = self.config
        wparams = a.world_params_file or str(find_config("world.yaml"))
        swarm_listeners, truth_listeners = self.listeners()
        cmd = executable("world") + [
            "--ros-args", "--params-file", wparams, "-p", f"scenario:={self.scenario_path}",
            "-p", f"robot_count:={self.n}", "-p", f"real_time_factor:={a.real_time_factor}",
            "-p", f"seed:={a.seed}", "-p", f"duration:={a.duration + 5.0}", "-p", f"physics:={a.physics}",
            "-p", f"wait_for_robots:={30.0 + 1.0 * self.n}",
            "-p", f"lockstep:={'false' if a.free_running else 'true'}", "-p", f"observers:={0 if a.free_running else 1}",
            "-p", f"control_rate:={self.robot_values['control_rate']}", "-p", f"start_timeout:={180.0 + 1.0 * self.n}",
            "-p", f"lockstep_timeout:={a.lockstep_timeout}",
            # nothing recorded or drawn may be missed at the start: the first period waits for the listeners
            "-p", f"listeners:={swarm_listeners}", "-p", f"truth_listeners:={truth_listeners}"]
        if self.swarm_key:  # a keyed swarm's world refuses run-time parameter changes too
            cmd += ["-p", f"swarm_key_file:={self.robot_values['swarm_key_file']}"]
        return cmd

    def markers_command(self) -> list[str]:
        return executable("markers") + self._markers_args()

    def robot_commands(self) -> list[tuple[str, list[int], list[str]]]:
        """(process name, its robot ids, its command) for every robot process of this host."""
        k = self.nodes_per_process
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
