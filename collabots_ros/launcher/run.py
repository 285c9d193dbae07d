"""One run of the launcher: its plan checked (launcher/plan.py), the domain leased, the measurement node made
(nodes/measure.py), the processes started (launcher/children.py), the loop functions run (launcher/loop.py),
everything stopped and the results written (launcher/results.py)."""
from __future__ import annotations

import math
import signal
import threading
import time

from collabots_ros.launcher.children import RunChildren
from collabots_ros.launcher.config import RunConfig
from collabots_ros.launcher.loop import LoopFunctions, ids_text
from collabots_ros.launcher.plan import RunPlan
from collabots_ros.launcher.results import SwarmResult, finish
from collabots_ros.processes import DomainLease, apply_dds_env, isolated_env
from collabots_ros.specs.launcher import DEFAULTS as D


class Swarm:
    def __init__(self, config: RunConfig):
        self.config = config
        self.plan = RunPlan(config)
        self.scenario, self.n, self.ring = self.plan.scenario, self.plan.n, self.plan.ring
        self.children = RunChildren(self.plan, lambda: bool(self._signalled))
        self.loop = LoopFunctions(self.children, self.say)
        self._signalled = 0
        self.m_node = None  # the MeasureNode, once run() has made it
        self.pattern = None  # the plug-in's metric (metrics/patterns.PatternMeter), set in run()
        self.samples: list = []
        self.measurement = None  # trajectories and the pheromone union, for experiments (cli/experiment/trails.py)

    def _on_signal(self, signum, frame) -> None:
        # a flag, not an exception: a KeyboardInterrupt raised inside rclpy's wait can be swallowed
        self._signalled = signum

    @property
    def interrupted(self) -> int:
        """The signal (SIGINT, SIGTERM) that ended the last run early, 0 if none: a caller running several
        (the experiments) stops there instead of going on with the next run."""
        return int(self._signalled or 0)

    def _measure_node(self, ctx):
        """The measurement of this run: the world's observer in lockstep, fed to the loop functions."""
        from collabots_ros.behaviour.params import BehaviourParams
        from collabots_ros.core.pheromone import PheromoneParams
        from collabots_ros.core.topomap import TopologicalMap
        from collabots_ros.trust.neighbourhood import Limits
        from collabots_ros.nodes.measure import MeasureNode, Topology
        from collabots_ros.param_spec import dataclass_from
        a, plan, values = self.config, self.plan, self.plan.robot_values
        target = self.scenario.targets[0]
        topo = Topology(target.center[0], target.center[1], self.ring, tolerance_r=D["ring_tolerance"],
                        tolerance_angle_frac=D["angle_tolerance"], v_max=BehaviourParams.from_values(values).max_speed)
        arena = self.scenario.arena
        places = TopologicalMap.grid(0.0, 0.0, arena.width, arena.height, float(values["map_spacing"])).n_places
        limits = Limits(max_robot_id=int(values["max_robot_id"]), position_limit=float(values["position_limit"]))
        node = MeasureNode(topo, a.target_ordering, exclude=self.loop.killed, comm_range=values["comm_range"],
                           pheromone=dataclass_from(PheromoneParams, values), n_places=places,
                           limits=limits, lockstep=not a.free_running and not a.robots_only,
                           watch_steps=a.robots_only and not a.free_running,
                           on_sample=self.loop.on_sample, swarm_key=plan.swarm_key,
                           key_window=float(values["swarm_key_window"]), context=ctx)
        self.loop.attach(node, topo, target)
        return node

    def run(self) -> SwarmResult:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        a = self.config
        lease = DomainLease(a.domain_id) if a.domain_id is None else None
        domain = lease.__enter__().domain_id if lease else a.domain_id
        ds = self.children.start_discovery_server()
        env = isolated_env(domain, network=a.network, discovery_server=ds)
        apply_dds_env(env)  # the measurement's own participant, before rclpy.init
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        metric = getattr(self.plan.plugin_cls, "metric", None)
        if metric and metric != "ordering":
            from collabots_ros.metrics.patterns import PatternMeter
            self.pattern = PatternMeter(metric, arena=(self.scenario.arena.width, self.scenario.arena.height),
                                        targets=[(t.center[0], t.center[1], t.light.intensity)
                                                 for t in self.scenario.targets])
        died: list[str] = []
        wall0 = time.monotonic()
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain, signal_handler_options=rclpy.SignalHandlerOptions.NO)
        node = self._measure_node(ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        m = node.m
        m.pattern = self.pattern
        self.m_node = node
        self._say_start(domain, ds)
        try:
            self.children.start(env)
            self.loop.spin(ex, died, lambda: self._signalled)
        except KeyboardInterrupt:
            self.loop.stop_reason = "interrupted (Ctrl-C)"
        finally:
            self.say(f"swarm: stopping ({self.loop.stop_reason}) ...")
            left = self.children.stop_all()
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
        self.samples, self.measurement = m.samples, m
        return finish(self.plan, self.loop, m, self.m_node, self.pattern, wall, died)

    def _say_start(self, domain: int, ds: str | None) -> None:
        a, plan, target = self.config, self.plan, self.scenario.targets[0]
        part = ("world only, " if a.world_only else "measurement only, " if a.measure_only else
                f"robots {ids_text(plan.ids)} here, " if a.robots_only else "")
        self.say(f"swarm: scenario {self.scenario.name}, {self.n} robots ({part}"
                 f"{math.ceil(len(plan.ids) / plan.nodes_per_process)} robot processes), domain {domain}, "
                 f"duration {a.duration:g} sim s, logs in {plan.out / 'logs'}")
        self.say(f"       DDS: UDP only, {'every interface' if a.network else '127.0.0.1'}, "
                 f"{'discovery server ' + ds if ds else 'SIMPLE discovery'}")
        self.say(f"       desired topology: ring r={self.ring:.2f} m around ({target.center[0]:g}, "
                 f"{target.center[1]:g}); formed when ordering factor >= {a.target_ordering:g}")

    def say(self, text: str) -> None:
        if not self.config.quiet:
            print(text, flush=True)


def _teardown(ex, node, ctx) -> None:
    import rclpy
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
