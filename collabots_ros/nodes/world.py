"""The world node: pybullet physics and the robots' sensors. It takes no decision for any robot.

    ros2 run collabots_ros world --ros-args -p scenario:=default -p real_time_factor:=1.0

Publishes /clock (sim time), per robot /robot_<id>/{odom, proximity, light, ground, cliff}, /world/status and
/world/ground_truth (for the measurement component only); drives each body from /robot_<id>/cmd_vel;
serves /world/link (collabots_msgs/srv/Link) for self-assembly links between touching bodies.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time

import numpy as np
import rclpy
import rclpy.executors
from collabots_msgs.msg import SensorFrame, Step, StepCommand, SwarmGroundTruth, WorldStatus
from collabots_msgs.srv import Link
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Illuminance, LaserScan, Range
from std_msgs.msg import Bool

from collabots_ros.config_paths import find_scenario
from collabots_ros.lockstep import ANNOUNCE, OBSERVER, Barrier, Command
from collabots_ros.node_params import (
    ParameterError,
    declare_all,
    swarm_key_param,
)
from collabots_ros.nodes import convert
from collabots_ros.nodes.convert import to_time
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.lockstep import COMMAND_QOS, COMMAND_TOPIC, FRAME_QOS, STEP_QOS, STEP_TOPIC
from collabots_ros.nodes.shutdown import quiet_main, ros_init, stopping
from collabots_ros.sim.physics import World, WorldParams
from collabots_ros.sim.scenario import ScenarioError, load_scenario
from collabots_ros.sim.sensors import RAY_OFFSET
from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
from collabots_ros.swarm_key import KEYED_PARAMS_REFUSED

LINK_WINDOW = 5.0  # sim s: with the swarm key, a link request stamped further from the world's clock is refused
SENSOR_QOS = qos_profile_sensor_data
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class LockstepError(Exception):
    """A robot that stopped answering (or never got ready): the run cannot go on exactly."""


class Pace:
    """The world's wall clock: pacing to real_time_factor (settable at run time: it paces from that moment on)
    and the real-time factor achieved between two reports."""

    def __init__(self, target: float) -> None:
        self.wall0 = self.last_wall = self.anchor_wall = time.monotonic()
        self.target, self.last_sim, self.anchor_sim = target, 0.0, 0.0

    def achieved(self, t: float) -> tuple[float, float]:
        """(real-time factor since the last call, wall s since the start)."""
        now = time.monotonic()
        rtf = (t - self.last_sim) / max(now - self.last_wall, 1e-9)
        self.last_wall, self.last_sim = now, t
        return rtf, now - self.wall0

    def wait(self, t: float, target: float) -> None:
        """Sleep until sim time t is due at `target` sim s per wall s (0: not at all)."""
        if target != self.target:
            self.target, self.anchor_wall, self.anchor_sim = target, time.monotonic(), t
        if target > 0:
            lag = (self.anchor_wall + (t - self.anchor_sim) / target) - time.monotonic()
            if lag > 0:
                time.sleep(lag)


class Every:
    """Fires once per period of sim time (no drift: the next due time advances by whole periods)."""

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self.due = 0.0

    def __call__(self, t: float) -> bool:
        if t + 1e-9 < self.due:
            return False
        self.due += self.period * max(1, math.floor((t - self.due) / self.period) + 1)
        return True


class WorldNode(Node):
    def __init__(self) -> None:
        super().__init__("world")
        p = declare_all(self, WORLD_NODE_PARAMS + PHYSICS_PARAMS)
        self.p = p
        # a keyed swarm: the parameter services are open to anyone on the domain, so they change nothing
        self.swarm_key = swarm_key_param(p["swarm_key_file"])
        self.refused_by_key: dict[str, int] = {}  # StepCommands and link requests that failed the swarm key
        self.link_stamps: dict[int, float] = {}  # with the key: the newest link request accepted per robot
        try:
            scenario = load_scenario(find_scenario(p["scenario"]))
            scenario = scenario.with_robots(int(p["robot_count"]))
            wp = WorldParams(**{f.name: p[f.name] for f in dataclasses.fields(WorldParams)})
            self.world = World(scenario, wp, gui=bool(p["gui"]))
        except (ScenarioError, FileNotFoundError, ValueError) as e:
            raise ParameterError(str(e)) from None
        self.scenario = scenario
        self.ids = self.world.spawn_robots()
        self.rng = np.random.default_rng(int(p["seed"]))
        self.lock = threading.Lock()
        self.commands: dict[int, tuple[float, float]] = {}  # written by the spinner, taken by run(): self.lock
        self.rtf_target = float(p["real_time_factor"])  # settable at run time

        # a command or link request that makes a callback fail is dropped and counted; the world goes on
        self.guard = CallbackGuard(lambda text: self.get_logger().error(text) if self.context.ok() else None)
        g = self.guard.wrap
        self.lockstep = bool(p["lockstep"])
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.status_pub = self.create_publisher(WorldStatus, "/world/status", 10)
        self.truth_pub = self.create_publisher(SwarmGroundTruth, "/world/ground_truth", 10)
        self.pubs: dict[int, tuple] = {}
        self.frame_pubs: dict[int, object] = {}  # lockstep: one SensorFrame per robot and period
        # the per-robot publishers without QoS event handlers: each handler is a waitable the executor visits on
        # every wake, and at 200 robots their Python bookkeeping held the answers of a period for seconds
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        for rid in self.ids:
            ns = f"/robot_{rid}"
            if self.lockstep:
                self.frame_pubs[rid] = self.create_publisher(SensorFrame, f"{ns}/sensors", FRAME_QOS,
                                                             event_callbacks=quiet)
                continue
            self.pubs[rid] = tuple(self.create_publisher(t, f"{ns}/{name}", SENSOR_QOS, event_callbacks=quiet)
                                   for t, name in ((Odometry, "odom"), (LaserScan, "proximity"),
                                                   (Illuminance, "light"), (Bool, "ground"), (Range, "cliff")))
            self.create_subscription(Twist, f"{ns}/cmd_vel", g(self._cmd_cb(rid), "cmd_vel"), 10,
                                     event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        if self.lockstep:
            self.cond = threading.Condition(self.lock)
            self.step_pub = self.create_publisher(Step, STEP_TOPIC, STEP_QOS)
            self.command_sub = self.create_subscription(StepCommand, COMMAND_TOPIC,
                                                        g(self._on_step_command, "step_command"), COMMAND_QOS)
            self.hello: dict[int, int] = {}  # robot -> process id
            self.ready: set[int] = set()  # robots (and OBSERVER) ready for the first period
            self.barrier: Barrier | None = None
            self.last_answer = time.monotonic()
        self.create_service(Link, "/world/link", g(self._on_link, default=Link.Response(success=False,
                                                                                    message="request failed")))
        self.sched = {k: Every(p[f"{k}_rate"]) for k in ("odom", "proximity", "light", "ground",
                                                          "ground_truth", "status")}
        # every robot process handles each /clock message in Python: send no more than its timers need
        self.clock_due = Every(p["clock_rate"])
        self.rejected_cmds = 0
        self.add_on_set_parameters_callback(
            g(self._on_set_parameters, default=SetParametersResult(successful=False, reason="internal error")))
        self.get_logger().info(
            f"world up: scenario {scenario.name} ({scenario.source}), {len(self.ids)} robots, "
            f"time step {wp.time_step:.4f} s, real_time_factor {p['real_time_factor']}")

    # --- inputs ----------------------------------------------------------------------------------
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        """Only real_time_factor gets here (the rest is read-only; rclpy checked its range)."""
        if self.swarm_key is not None:
            return SetParametersResult(successful=False, reason=KEYED_PARAMS_REFUSED)
        for q in params:
            if q.name == "real_time_factor":
                self.rtf_target = float(q.value)  # run() re-anchors its pacing on the change
                self.get_logger().info(f"real_time_factor set to {self.rtf_target}")
        return SetParametersResult(successful=True)

    def _on_step_command(self, m: StepCommand) -> None:
        if reason := convert.lockstep_reject_reason(self.swarm_key, m):  # not from a key holder: no effect
            self.refused_by_key[reason] = self.refused_by_key.get(reason, 0) + 1
            return
        with self.cond:
            if m.phase == StepCommand.HELLO and m.robot_id in self.world.robot_ids:
                self.hello[int(m.robot_id)] = int(m.process_id)
            elif m.phase == StepCommand.READY and (m.robot_id in self.hello or m.robot_id == OBSERVER):
                self.ready.add(int(m.robot_id))
            elif m.phase == StepCommand.LEAVE and self.barrier is not None:
                gone = [int(r) for r in m.remove_ids] if m.robot_id == OBSERVER else [int(m.robot_id)]
                self.barrier.remove(gone)
                self.get_logger().info(f"lockstep: robots {gone} leave the run at period {self.barrier.period}")
                self.cond.notify_all()
            elif m.phase == StepCommand.COMMAND and self.barrier is not None:
                v, w = float(m.v), float(m.omega)
                if not (math.isfinite(v) and math.isfinite(w)):
                    self.rejected_cmds += 1
                    v = w = 0.0
                links = [(int(o), bool(a), bool(h)) for o, a, h in zip(m.link_other, m.link_attach, m.link_hinge)]
                cmd = Command(int(m.robot_id), v, w, (int(m.states_sent), int(m.chirps_sent), int(m.deposits_sent)),
                              links)
                if self.barrier.offer(int(m.period), int(m.robot_id), cmd, list(m.remove_ids), bool(m.stop)):
                    self.last_answer = time.monotonic()
                    self.cond.notify_all()
            else:
                return

    def _cmd_cb(self, rid: int):
        def cb(msg: Twist) -> None:
            v, w = msg.linear.x, msg.angular.z
            if not (math.isfinite(v) and math.isfinite(w)):
                self.rejected_cmds += 1
                return
            with self.lock:  # run() takes and clears the commands under it, in the main thread
                self.commands[rid] = (v, w)
        return cb

    def _on_link(self, req: Link.Request, res: Link.Response) -> Link.Response:
        if self.lockstep:  # the robots' links come in their StepCommands, in a fixed order; anyone else's would not
            res.success, res.message = False, "lockstep: links are requested in the robots' StepCommands"
            return res
        if reason := convert.link_reject_reason(self.swarm_key, req, self.link_stamps, self.world.sim_time,
                                                LINK_WINDOW):
            self.refused_by_key[reason] = self.refused_by_key.get(reason, 0) + 1
            res.success, res.message = False, f"swarm key: {reason}"
            return res
        with self.lock:
            if req.attach:
                res.success, res.message = self.world.attach(int(req.robot_a), int(req.robot_b), hinge=bool(req.hinge))
            else:
                res.success = self.world.detach(int(req.robot_a), int(req.robot_b))
                res.message = (f"robots {req.robot_a} and {req.robot_b} released" if res.success
                               else f"robots {req.robot_a} and {req.robot_b} were not linked")
        self.get_logger().info(f"link request {req.robot_a}-{req.robot_b} attach={req.attach} hinge={req.hinge}: "
                               f"{res.message}")
        return res

    # --- outputs ---------------------------------------------------------------------------------
    def publish_sensors(self, t: float) -> bool:
        """Publish every sensor that is due at sim time t; True when a status report is due too."""
        w, stamp = self.world, to_time(t)
        due = {k: s(t) for k, s in self.sched.items()}
        ids = w.robot_ids
        if due["proximity"] and ids:
            scans = w.proximity_many(ids, self.rng)
        r = w.params.robot_radius
        # the cliff (drop) sensor is a ground sensor too: same rate, one ray batch for all robots
        drops = w.cliff_many(ids) if due["ground"] and ids else None
        for k, rid in enumerate(ids):
            odom_pub, scan_pub, light_pub, ground_pub, cliff_pub = self.pubs[rid]
            if due["odom"]:
                odom_pub.publish(convert.odometry(rid, stamp, *w.odometry(rid, self.rng)))
            if due["proximity"]:
                # ranges from the body centre (the rays start just outside the hull)
                scan_pub.publish(convert.proximity_scan(rid, stamp, w.ray_angles, scans[k] + r + RAY_OFFSET,
                                                        r, r + RAY_OFFSET + w.params.proximity_range))
            if due["light"]:
                light_pub.publish(convert.illuminance(rid, stamp, w.light(rid, self.rng)))
            if due["ground"]:
                ground_pub.publish(Bool(data=w.ground(rid)))
                cliff_pub.publish(convert.cliff_range(rid, stamp, drops[k], w.params.cliff_range))
        if due["ground_truth"]:
            self.truth_pub.publish(convert.ground_truth(stamp, ids, w.ground_truth_all()))
        return due["status"]

    def publish_status(self, t: float, wall: float, rtf: float, active: int) -> None:
        self.status_pub.publish(convert.world_status(t, wall, rtf, self.rtf_target, len(self.ids), active,
                                                     sorted(self.world.links())))

    def wait_for_robots(self, timeout: float) -> None:
        """Hold the clock until every robot node is up (it sends cmd_vel once it has odometry)."""
        if timeout <= 0:
            return
        end = time.monotonic() + timeout
        heard: set[int] = set()
        next_log = time.monotonic() + 5.0
        while rclpy.ok() and time.monotonic() < end:
            with self.lock:
                heard |= set(self.commands)
            if len(heard) >= len(self.ids):
                break
            with self.lock:
                self.clock_pub.publish(Clock(clock=to_time(0.0)))
                self.publish_sensors(0.0)
                for s in self.sched.values():
                    s.due = 0.0
            if time.monotonic() >= next_log:
                next_log += 5.0
                self.get_logger().info(f"waiting for robots: {len(heard)}/{len(self.ids)} up")
            time.sleep(0.1)
        self.get_logger().info(f"starting the clock with {len(heard)}/{len(self.ids)} robots up")

    # --- lockstep (docs/lockstep.md) -------------------------------------------------------------
    def publish_frames(self, t: float, k: int, ids: list[int], links: dict[int, list], truth: bool = True) -> bool:
        """Every sensor due at t, one SensorFrame per live robot; ground truth if due. True when the status is."""
        w, stamp = self.world, to_time(t)
        due = {kind: s(t) for kind, s in self.sched.items()}
        if ids:
            if due["odom"] or not hasattr(self, "_odom"):
                self._odom = {rid: row for rid, row in zip(ids, w.odometry_many(ids, self.rng))}
            scans = w.proximity_many(ids, self.rng) if due["proximity"] else None
            lights = w.light_many(ids, self.rng) if due["light"] else None
            grounds = w.ground_many(ids) if due["ground"] else None
            drops = w.cliff_many(ids) if due["ground"] else None
        fresh = ((SensorFrame.ODOM if due["odom"] else 0) | (SensorFrame.PROXIMITY if due["proximity"] else 0)
                 | (SensorFrame.LIGHT if due["light"] else 0) | (SensorFrame.GROUND if due["ground"] else 0))
        r, pr = w.params.robot_radius, w.params
        for j, rid in enumerate(ids):
            odom = self._odom.get(rid)
            if odom is None:  # joined after the last odometry reading
                odom = self._odom[rid] = w.odometry_many([rid], self.rng)[0]
            self.frame_pubs[rid].publish(convert.sensor_frame(
                rid, k, stamp, fresh, odom, scans[j] + r + RAY_OFFSET if scans is not None else None, w.ray_angles,
                r, r + RAY_OFFSET + pr.proximity_range, lights[j] if lights is not None else 0.0,
                bool(grounds[j]) if grounds is not None else False, drops[j] if drops is not None else pr.cliff_range,
                pr.cliff_range, links.pop(rid, [])))
        if due["ground_truth"] and truth:
            self.truth_pub.publish(convert.ground_truth(stamp, w.robot_ids, w.ground_truth_all()))
        self._truth_due = due["ground_truth"] and truth
        return due["status"]

    def _step_msg(self, k: int, t: float, **kw) -> Step:
        m = Step(period=k, **kw)
        m.header.stamp, m.header.frame_id = to_time(t), "world"
        return m

    def lockstep_start(self, timeout: float, observers: int) -> None:
        """Announce until every robot (and observer) is ready; LockstepError naming the others at the timeout."""
        end = time.monotonic() + timeout
        next_log = time.monotonic() + 5.0
        ids = list(self.ids)
        while rclpy.ok():
            with self.lock:
                procs = len(set(self.hello.values())) if len(self.hello) >= len(ids) else 0
                ready = set(self.ready)
            # the observer, the recorder and the markers node take ground truth from the first period on
            watchers = min(observers, 1) + int(self.p["listeners"])
            if (all(r in ready for r in ids) and sum(1 for r in ready if r == OBSERVER) >= min(observers, 1)
                    and self.truth_pub.get_subscription_count() >= watchers):
                break
            # the frames of the announce make each robot's frame reader match; nothing in them is used. A robot
            # says HELLO and READY until the announce lists it as heard (start-up traffic O(robots), not O(robots)
            # per announce: at 200 robots the repeats buried the world's reader for tens of seconds)
            with self.lock:
                hello = sorted(self.hello)
            self.publish_frames(0.0, ANNOUNCE, [r for r in ids if r not in ready], {}, truth=False)
            self.step_pub.publish(convert.sign(self.swarm_key, self._step_msg(0, 0.0, announce=True, robot_processes=procs, robot_ids=ids,
                                                 listeners=int(self.p["listeners"]), hello_ids=hello,
                                                 ready_ids=sorted(ready))))
            now = time.monotonic()
            if now >= end:
                raise LockstepError(f"robots {[r for r in ids if r not in ready]} not ready within {timeout:g} wall s "
                                    f"({len(self.hello)}/{len(ids)} said hello; no hello from "
                                    f"{[r for r in ids if r not in self.hello]}; Step readers matched "
                                    f"{self.step_pub.get_subscription_count()}, StepCommand writers matched "
                                    f"{self.command_sub.get_publisher_count()})")
            if now >= next_log:
                next_log += 5.0
                self.get_logger().info(f"lockstep: waiting for robots: {len(self.hello)}/{len(ids)} said hello, "
                                       f"{len(ready & set(ids))} ready")
            time.sleep(0.1)
        time.sleep(0.3)  # the last matches (each side of a writer-reader pair learns of the other on its own)
        self.get_logger().info(f"lockstep: {len(ids)} robots in {len(set(self.hello.values()))} processes ready")

    def run_lockstep(self) -> None:
        w, p = self.world, self.p
        steps = max(1, round(1.0 / float(p["control_rate"]) / w.params.time_step))
        period = steps * w.params.time_step
        observers = int(p["observers"])
        self.lockstep_start(float(p["start_timeout"]), observers)
        self.rng = np.random.default_rng(int(p["seed"]))  # the announce drew noise: start from the seed again
        for sched in self.sched.values():
            sched.due = 0.0
        timeout, duration = float(p["lockstep_timeout"]), float(p["duration"])
        with self.lock:
            self.barrier = b = Barrier(list(self.ids), observers=observers)
        links: dict[int, list] = {}
        self.period_walls: list[tuple[float, float]] = []  # wall s per period: (waiting for answers, the rest)
        pace = Pace(self.rtf_target)
        k = 0
        while rclpy.ok():
            t = k * period
            w0 = time.perf_counter()
            with self.lock:
                status_due = self.publish_frames(t, k, list(b.live), links)
                self.clock_pub.publish(Clock(clock=to_time(t)))
                end = b.stop or (duration and t >= duration - 1e-9)
                b.observer_due = bool(observers and self._truth_due and not end)
                step = self._step_msg(k, t, stop=bool(end), observe=b.observer_due, robot_ids=list(b.live))
                totals = b.totals()
                step.counted_ids = b.counted()
                step.states_sent = [c[0] for c in totals]
                step.chirps_sent = [c[1] for c in totals]
                step.deposits_sent = [c[2] for c in totals]
                self.last_answer = time.monotonic()
            self.step_pub.publish(convert.sign(self.swarm_key, step))
            if status_due:
                rtf, wall = pace.achieved(t)
                self.publish_status(t, wall, rtf, len(b.live))
                self.get_logger().info(f"sim {t:7.1f} s  real-time factor {rtf:5.2f}  robots live {len(b.live)}")
            if end:
                self.get_logger().info(f"lockstep: the run ends at period {k} (sim {t:.1f} s)"
                                       + (" at the observer's request" if b.stop else ""))
                time.sleep(0.2)
                return
            w1 = time.perf_counter()
            with self.cond:
                while not b.complete() and rclpy.ok():
                    self.cond.wait(0.05)
                    if time.monotonic() - self.last_answer > timeout:
                        raise LockstepError(f"robots {b.waiting_for()} did not answer period {k} (sim {t:.1f} s) "
                                            f"within {timeout:g} wall s")
                w2 = time.perf_counter()
                commands = b.close()
                for c in commands:  # in robot id order
                    w.set_command(c.robot_id, c.v, c.omega)
                for c in commands:
                    for other, attach, hinge in c.links:
                        links.setdefault(c.robot_id, []).append((other, attach, *self._link(c.robot_id, other,
                                                                                           attach, hinge)))
                w.step(steps)
                t = w.sim_time
                self._update_gates(t)
            self.period_walls.append((w2 - w1, (w1 - w0) + (time.perf_counter() - w2)))
            k += 1
            pace.wait(t, self.rtf_target)

    def _update_gates(self, t: float) -> None:
        for gate in self.world.gates:  # the scenario's mid-run closings (sim/terrain.py, Gate)
            if gate.update(t):
                self.get_logger().info(f"sim {t:.1f} s: a passage closes (scenario event at {gate.at:g} s)")

    def _link(self, a: int, b: int, attach: bool, hinge: bool) -> tuple[bool, str]:
        if attach:
            ok, msg = self.world.attach(a, b, hinge=hinge)
        else:
            ok = self.world.detach(a, b)
            msg = f"robots {a} and {b} released" if ok else f"robots {a} and {b} were not linked"
        self.get_logger().info(f"link request {a}-{b} attach={attach} hinge={hinge}: {msg}")
        return ok, msg

    # --- the loop --------------------------------------------------------------------------------
    def run(self) -> None:
        if self.lockstep:
            self.run_lockstep()
            return
        w = self.world
        self.wait_for_robots(float(self.p["wait_for_robots"]))
        tick = 1.0 / float(self.p["tick_rate"])
        steps_per_tick = max(1, round(tick / w.params.time_step))
        tick = steps_per_tick * w.params.time_step
        duration = float(self.p["duration"])
        pace = Pace(self.rtf_target)
        while rclpy.ok():
            t = w.sim_time
            if duration and t >= duration:
                break
            with self.lock:
                for rid, (v, om) in list(self.commands.items()):
                    if rid in w.robot_ids:
                        w.set_command(rid, v, om)  # stamped now; the cmd_timeout stops silent robots
                self.commands.clear()
                w.step(steps_per_tick)
                t = w.sim_time
                self._update_gates(t)
                if self.clock_due(t):
                    self.clock_pub.publish(Clock(clock=to_time(t)))
                status_due = self.publish_sensors(t)
            if status_due:
                rtf, wall = pace.achieved(t)
                active = len(w.commanded_ids())
                self.publish_status(t, wall, rtf, active)
                self.get_logger().info(f"sim {t:7.1f} s  real-time factor {rtf:5.2f}  robots active "
                                       f"{active}/{len(w.robot_ids)}")
            pace.wait(t, self.rtf_target)


def _spin_quietly(executor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt, rclpy.executors.ShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise


def main(args: list[str] | None = None) -> int:
    return quiet_main(_run, args)


def _run(args: list[str] | None) -> int:
    if (err := ros_init("world", args=args)) is not None:
        print(err, file=sys.stderr)
        return 2
    node = None
    executor = SingleThreadedExecutor()
    spinner = None
    try:
        node = WorldNode()
        executor.add_node(node)
        spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
        spinner.start()
        node.run()
    except ParameterError as e:
        print(f"world: {e}", file=sys.stderr)
        return 2
    except LockstepError as e:
        print(f"world: lockstep: {e}", file=sys.stderr, flush=True)
        return 3
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a publish raced the signal handler's shutdown ("publisher's context is invalid"): a stop
    finally:
        _close(node, executor, spinner)
    return 0


def _close(node, executor, spinner) -> None:
    """Shut down without a traceback whatever signal arrives meanwhile (a second SIGINT, a SIGTERM)."""
    stopping()
    try:
        if node is not None:
            node.world.close()
            print(f"world: stopped at sim time {node.world.sim_time:.1f} s", file=sys.stderr, flush=True)
            if getattr(node, "period_walls", None):
                waits = sorted(x for x, _ in node.period_walls)
                rest = sorted(y for _, y in node.period_walls)
                print(f"world: lockstep {len(waits)} periods, wall ms per period: waiting for answers median "
                      f"{1e3 * waits[len(waits) // 2]:.2f}, stepping and publishing median {1e3 * rest[len(rest) // 2]:.2f}",
                      file=sys.stderr, flush=True)
            if getattr(node, "refused_by_key", None):
                print("world: step commands and link requests refused by the swarm key: "
                      + ", ".join(f"{r} {n}" for r, n in sorted(node.refused_by_key.items())), file=sys.stderr, flush=True)
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=2.0)  # a spinner still inside rcl at exit aborts the process ("terminate called")
        if node is not None:
            node.destroy_node()
    except Exception:  # noqa: BLE001, S110 - the context may already be gone at shutdown
        pass
    rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
