"""The world's side of lockstep (docs/lockstep.md): the barrier of a period (every live robot's StepCommand),
the announce until every robot is ready, one SensorFrame per robot and period, and the loop that steps the
physics once every answer is in. Part of nodes/world.py's WorldNode; the bookkeeping is collabots_ros.lockstep's."""
from __future__ import annotations

import math
import os
import time

import numpy as np
import rclpy
from collabots_msgs.msg import SensorFrame, Step, StepCommand, StepCommands
from rclpy.event_handler import SubscriptionEventCallbacks
from rosgraph_msgs.msg import Clock

from collabots_ros.lockstep import ANNOUNCE, OBSERVER, Barrier, Command
from collabots_ros.nodes import world_convert
from collabots_ros.nodes.convert import to_time
from collabots_ros.nodes.lockstep import BATCH_TOPIC, COMMAND_QOS, COMMAND_TOPIC, FRAME_QOS, STEP_QOS, STEP_TOPIC
from collabots_ros.nodes.polled import Polled, SampleWait, polled_subscription, take_each
from collabots_ros.nodes.world_pace import Pace
from collabots_ros.sim.sensors import RAY_OFFSET
from collabots_ros.trust import signing

SETTLE, SETTLE_SERVER = 0.3, 1.5  # wall s after the last match is counted, before the first period


class LockstepError(Exception):
    """A robot that stopped answering (or never got ready): the run cannot go on exactly."""


class WorldLockstep:
    """The lockstep side of WorldNode."""

    def _open_robot_frames(self, rid: int, quiet) -> None:
        self.frame_pubs[rid] = self.create_publisher(SensorFrame, f"/robot_{rid}/sensors", FRAME_QOS,
                                                     event_callbacks=quiet)

    def _open_lockstep(self) -> None:
        g = self.guard.wrap
        self.step_pub = self.create_publisher(Step, STEP_TOPIC, STEP_QOS)
        # the answers are taken by the lockstep loop itself (polled), not by the spinner: woken for each of a
        # period's answers, rclpy's executor passed over every entity of the node each time (0.35 ms of CPU an
        # answer at 200 robots, 41% of the world's CPU; docs/scaling.md)
        self.command_sub = polled_subscription(self, Polled(), StepCommand, COMMAND_TOPIC, COMMAND_QOS,
                                               SubscriptionEventCallbacks(use_default_callbacks=False))
        self.batch_sub = polled_subscription(self, Polled(), StepCommands, BATCH_TOPIC, COMMAND_QOS,
                                             SubscriptionEventCallbacks(use_default_callbacks=False))
        self.command_wait = SampleWait(self, [self.command_sub, self.batch_sub])
        self.on_command = g(self._on_step_command, "step_command")
        self.on_commands = g(self._on_step_commands, "step_commands")
        self.hello: dict[int, int] = {}  # robot -> process id
        self.ready: set[int] = set()  # robots (and OBSERVER) ready for the first period
        # start-up generation: one more whenever the set of processes heard changes (a new HELLO, a robot's
        # new process, a restart). A READY counts only for the generation it was checked against, so a
        # restarted process's readers are matched by every writer before the first period.
        self.generation = 0
        self.barrier: Barrier | None = None
        self.last_answer = time.monotonic()

    def take_commands(self, timeout: float) -> None:
        """Handle every StepCommand queued, then those that come within `timeout` wall s (0: the queued ones);
        returns early once a period's barrier is complete."""
        end = time.monotonic() + timeout
        while True:
            take_each(self.batch_sub, StepCommands, self.on_commands, self._malformed_command)
            take_each(self.command_sub, StepCommand, self.on_command, self._malformed_command)
            left = end - time.monotonic()
            if left <= 0.0 or (self.barrier is not None and self.barrier.complete()) or not rclpy.ok():
                return
            self.command_wait.wait(left)

    def _malformed_command(self) -> None:
        self.rejected_cmds += 1  # not one any robot sent

    def _on_step_command(self, m: StepCommand) -> None:
        if reason := signing.lockstep_reject_reason(self.swarm_key, m):  # not from a key holder: no effect
            self.refused_by_key[reason] = self.refused_by_key.get(reason, 0) + 1
            return
        with self.lock:
            if m.phase == StepCommand.HELLO and m.robot_id in self.world.robot_ids:
                if self.hello.get(int(m.robot_id)) != int(m.process_id):
                    self.hello[int(m.robot_id)] = int(m.process_id)
                    self._new_generation()
            elif (m.phase == StepCommand.READY and (m.robot_id in self.hello or m.robot_id == OBSERVER)
                    and m.period == self.generation):
                self.ready.add(int(m.robot_id))
            elif m.phase == StepCommand.LEAVE and self.barrier is None and m.robot_id == OBSERVER:
                # before the first period: the launcher restarts these robots' process; forget their HELLO
                gone = [int(r) for r in m.remove_ids]
                for r in gone:
                    self.hello.pop(r, None)
                self._new_generation()
                self.get_logger().info(f"lockstep: robots {gone} start again (their process was restarted or lost)")
            elif m.phase == StepCommand.LEAVE and self.barrier is not None:
                gone = [int(r) for r in m.remove_ids] if m.robot_id == OBSERVER else [int(m.robot_id)]
                self.barrier.remove(gone)
                self.get_logger().info(f"lockstep: robots {gone} leave the run at period {self.barrier.period}")
            elif m.phase == StepCommand.COMMAND and self.barrier is not None:
                cmd = self._command(m.robot_id, m.v, m.omega, (m.states_sent, m.chirps_sent, m.deposits_sent),
                                    zip(m.link_other, m.link_attach, m.link_hinge))
                if self.barrier.offer(int(m.period), int(m.robot_id), cmd, list(m.remove_ids), bool(m.stop)):
                    self.last_answer = time.monotonic()

    def _command(self, rid, v, w, sent, links) -> Command:
        """A robot's answer as the barrier holds it; a speed that is not finite is counted and taken as a stop.
        The caller holds the lock."""
        v, w = float(v), float(w)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.rejected_cmds += 1
            v = w = 0.0
        return Command(int(rid), v, w, tuple(int(c) for c in sent),
                       [(int(o), bool(a), bool(h)) for o, a, h in links])

    def _on_step_commands(self, m: StepCommands) -> None:
        """A robot process's COMMAND answers of a period, each offered as its own StepCommand would be."""
        if reason := signing.lockstep_reject_reason(self.swarm_key, m):  # not from a key holder: no effect
            self.refused_by_key[reason] = self.refused_by_key.get(reason, 0) + 1
            return
        n, counts = len(m.robot_ids), list(m.link_count)
        if (any(len(a) != n for a in (m.v, m.omega, m.states_sent, m.chirps_sent, m.deposits_sent, counts))
                or max(counts, default=0) > 16
                or not sum(counts) == len(m.link_other) == len(m.link_attach) == len(m.link_hinge)):
            self.rejected_cmds += 1  # the arrays do not line up: none of it is used
            return
        period, j = int(m.period), 0
        with self.lock:
            if self.barrier is None:
                return
            for i, rid in enumerate(m.robot_ids):
                if rid == OBSERVER:  # the observer answers for itself, in a StepCommand
                    self.rejected_cmds += 1
                    continue
                c = counts[i]
                cmd = self._command(rid, m.v[i], m.omega[i], (m.states_sent[i], m.chirps_sent[i], m.deposits_sent[i]),
                                    zip(m.link_other[j:j + c], m.link_attach[j:j + c], m.link_hinge[j:j + c]))
                j += c
                if self.barrier.offer(period, int(rid), cmd, [], False):
                    self.last_answer = time.monotonic()

    def _new_generation(self) -> None:
        """The processes heard changed: every READY is to be checked again (the caller holds the lock)."""
        self.generation += 1
        self.ready.clear()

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
            self.frame_pubs[rid].publish(world_convert.sensor_frame(
                rid, k, stamp, fresh, odom, scans[j] + r + RAY_OFFSET if scans is not None else None, w.ray_angles,
                r, r + RAY_OFFSET + pr.proximity_range, lights[j] if lights is not None else 0.0,
                bool(grounds[j]) if grounds is not None else False, drops[j] if drops is not None else pr.cliff_range,
                pr.cliff_range, links.pop(rid, [])))
        if due["ground_truth"] and truth:
            self.truth_pub.publish(world_convert.ground_truth(stamp, w.robot_ids, w.ground_truth_all()))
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
            watchers = min(observers, 1) + int(self.p["truth_listeners"])
            if (all(r in ready for r in ids) and sum(1 for r in ready if r == OBSERVER) >= min(observers, 1)
                    and self.truth_pub.get_subscription_count() >= watchers):
                break
            # the frames of the announce make each robot's frame reader match; nothing in them is used. A robot
            # says HELLO and READY until the announce lists it as heard (start-up traffic O(robots), not O(robots)
            # per announce: at 200 robots the repeats buried the world's reader for tens of seconds)
            with self.lock:
                hello, generation = sorted(self.hello), self.generation
            self.publish_frames(0.0, ANNOUNCE, [r for r in ids if r not in ready], {}, truth=False)
            self.step_pub.publish(signing.sign(self.swarm_key, self._step_msg(generation, 0.0, announce=True, robot_processes=procs, robot_ids=ids,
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
            self.take_commands(0.1)
        # the last matches: each side of a writer-reader pair learns of the other on its own, and only the writer's
        # side is counted above. Through a discovery server (hosts), the server relays each side's news: a recorder
        # on another host once matched the ground truth writer after its first sample (t = 0) had gone
        time.sleep(SETTLE_SERVER if os.environ.get("ROS_DISCOVERY_SERVER") else SETTLE)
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
            self.step_pub.publish(signing.sign(self.swarm_key, step))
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
            while rclpy.ok():
                self.take_commands(0.05)
                with self.lock:
                    if b.complete():
                        break
                    if time.monotonic() - self.last_answer > timeout:
                        raise LockstepError(f"robots {b.waiting_for()} did not answer period {k} (sim {t:.1f} s) "
                                            f"within {timeout:g} wall s")
            with self.lock:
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
