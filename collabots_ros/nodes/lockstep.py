"""A robot process's side of lockstep (docs/lockstep.md): it ticks its robot nodes on the world's Step.

One per process, whatever the number of robot nodes in it: one subscription to /world/step, one publisher of
/world/step_command, and the process's shared swarm subscriptions (FanOut) holding every sample in an Inbox
until its period. On Step k the driver
1. takes each of its nodes' SensorFrame for period k (the world published them before the Step),
2. waits until the inbox holds every swarm message the Step says was published before k (a wall-clock
   bound, `lockstep_wait`: past it the period goes on without them, counted and logged, never a hang),
3. applies the frames, hands the held samples stamped before k to the nodes in their fixed order, ticks the
   nodes in robot-id order and publishes their answers.
Before the first period the world announces itself; the nodes say HELLO (with their process), then READY
once every subscription a period needs has matched its publishers, each until the announce lists them as
heard.
"""
from __future__ import annotations

import os
import socket
import time
import zlib

from collabots_msgs.msg import SensorFrame, Step, StepCommand, StepCommands
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from collabots_ros.lockstep import ANNOUNCE, Inbox
from collabots_ros.trust import signing
from collabots_ros.nodes.polled import Polled, SampleWait, polled_subscription, take_each, take_raw
from collabots_ros.wire import NS

STEP_TOPIC, COMMAND_TOPIC = "/world/step", "/world/step_command"
BATCH_TOPIC = "/world/step_commands"  # a process's COMMAND answers of a period, one StepCommands
STEP_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST)
COMMAND_QOS = QoSProfile(depth=4096, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
FRAME_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
SWARM_DEPTH = 8192  # lockstep: a swarm subscription's history; a period's samples from every robot must fit
START_LOG = 10.0  # wall s between a process's start-up reports while it waits for the first period
# announces (0.1 wall s apart) a process hears while one of its nodes still has no frame, before that node's
# frame reader is made anew; START_LOG checks with the world's Step writer matched and no announce heard,
# before the Step reader is (a DDS match that came on one side only: docs/deployment.md)
RENEW_ANNOUNCES, RENEW_SILENT_CHECKS = 100, 2
POLL_SLEEP = 0.0002  # wall s between looks while a period's inputs are still on their way
# lockstep: the executor's pass over every entity (parameter services, the start-up log's timer) comes after a
# Step, at most every EXECUTOR_PASS wall s, and every IDLE_PASS wall s while no Step comes. A pass costs a
# process of 125 nodes about 15 ms: on a wall-clock cadence alone, a run slower than real time paid for
# passes it never needed (1000 robots across hosts at 0.026x: 4 a wall s, 150 a sim s)
EXECUTOR_PASS, IDLE_PASS = 0.25, 5.0


def poll_until(ready, deadline: float, alive=lambda: True) -> bool:
    """Call ready() every POLL_SLEEP wall s until it is true (True), or the monotonic deadline passes or alive()
    turns false (False): a period's inputs are on their way through DDS's own threads, into histories nothing
    needs to spin for."""
    while not ready():
        if time.monotonic() >= deadline or not alive():
            return False
        time.sleep(POLL_SLEEP)
    return True


def process_id() -> int:
    """Which process this is, across hosts (the nodes of one process share its swarm readers)."""
    return zlib.crc32(socket.gethostname().encode()) << 32 | os.getpid()


class FrameReader:
    """A robot node's SensorFrame subscription (polled): the frame of a given period."""

    def __init__(self, sub) -> None:
        self.sub = sub
        self.latest: SensorFrame | None = None
        self.seen_any = False

    def take(self, period: int | None) -> SensorFrame | None:
        """The frame of `period` if it has arrived (older ones are dropped); period None: any (announce)."""
        while True:
            data = take_raw(self.sub, SensorFrame)
            if data is None:
                break
            try:
                f = deserialize_message(data, SensorFrame)
            except Exception:  # noqa: BLE001 - not a frame the world sent
                continue
            self.seen_any = True
            if f.period != ANNOUNCE and (period is None or f.period >= period):
                self.latest = f
        f = self.latest
        return f if f is not None and (period is None or f.period == period) else None


class LockstepDriver:
    """Ticks the robot nodes of this process on /world/step; see the module docstring."""

    def __init__(self, period: float, wait: float) -> None:
        self.period, self.wait = period, wait
        self.members: list = []  # RobotNodes, ascending robot id
        self.node = None
        self.fanout = None
        self.next_period = 0
        self.started = False  # the first period has come
        self.stopped = False
        self.gaps = 0  # periods that went on without every input (past `wait`)
        self.pid = process_id()
        self.announces = 0  # announce Steps heard before the first period
        self.hellos = 0
        self.last_announce: tuple[int, int] | None = None  # (robots, processes) the last announce counted
        self.joined: dict[int, float] = {}  # robot id -> monotonic s its node joined (was made)
        self.frame_marks: dict[int, int] = {}  # robot id -> announces heard when its wait for a frame was last counted from
        self.silent_checks = 0  # start-up checks in a row with the Step writer matched and no announce heard
        self.renewed = 0  # readers made anew before the first period
        self.start_send_failures = 0  # HELLOs and READYs the writer could not take (said again)
        self.matched: set[int] = set()  # robots whose first READY has been logged

    def join(self, node, fanout) -> None:
        """A robot node of this process (the first one holds the driver's subscription and publisher)."""
        if self.node is None:
            self.node, self.fanout = node, fanout
            self.key = node.swarm_key  # the process's nodes share one key file (the launcher gives them the same)
            fanout.inbox = Inbox(round(self.period * NS))
            fanout.depth = SWARM_DEPTH
            self.pub = node.create_publisher(StepCommand, COMMAND_TOPIC, COMMAND_QOS)
            self.batch_pub = node.create_publisher(StepCommands, BATCH_TOPIC, COMMAND_QOS)
            self.step_sub = self._step_subscription()
            # until the first period: what this process sees of the world, every START_LOG wall s
            self.start_timer = node.create_timer(START_LOG, node.guard.wrap(self._log_start, "start log"),
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.members.append(node)
        self.members.sort(key=lambda n: n.robot_id)
        self.joined[node.robot_id] = time.monotonic()

    def _step_subscription(self):
        return polled_subscription(self.node, Polled(), Step, STEP_TOPIC, STEP_QOS,
                                   SubscriptionEventCallbacks(use_default_callbacks=False))

    def spin(self, executor) -> None:
        """The process's loop in lockstep: the Steps taken here as they come (a wait set of the Step reader alone),
        the executor's pass over every entity of every node (parameter services, the start-up log's timer) after a
        Step at most every EXECUTOR_PASS wall s, and every IDLE_PASS wall s while none comes. Woken by the executor
        for each Step, a process of 100 nodes spent 9 ms of CPU a wake in that pass (docs/scaling.md). Until
        rclpy shuts down (a signal)."""
        on_step = self.node.guard.wrap(self._on_step, "step")
        waiter, last_pass, stepped = None, 0.0, False
        while self.node.context.ok():
            took = take_each(self.step_sub, Step, on_step, lambda: self.node.hood.reject("malformed lockstep Step")) > 0
            stepped = stepped or took
            now = time.monotonic()
            due = last_pass + (EXECUTOR_PASS if stepped else IDLE_PASS)
            if now >= due:
                executor.spin_once(timeout_sec=0.0)
                last_pass, stepped = now, False
                due = now + IDLE_PASS
            if not took:
                if waiter is None or waiter.subs[0] is not self.step_sub:  # a renewed reader
                    waiter = SampleWait(self.node, [self.step_sub])
                waiter.wait(max(0.0, min(due - now, EXECUTOR_PASS)))

    # --- before the first period ---------------------------------------------------------------
    def _log_start(self) -> None:
        if self.started or self.stopped:
            self.node.destroy_timer(self.start_timer)
            return
        self.renew_stalled()
        waits = [w for n in self.members if self.last_announce is not None
                 and (w := self.waiting_for(n, *self.last_announce))]
        self.node.get_logger().info(
            f"lockstep: waiting for the first period: {self.announces} announces heard, {self.hellos} hellos sent; "
            f"world Step writers matched {self.step_sub.get_publisher_count()}, StepCommand readers matched "
            f"{self.pub.get_subscription_count()}" + ("; " + "; ".join(waits) if waits else ""))

    def renew_stalled(self) -> None:
        """Make anew a reader whose writer is matched on the reader's side only: through a discovery server,
        with hundreds of endpoints a participant, a reader can count the world's writer as matched while the
        world never learns of the reader, and the start-up waits for it until start_timeout (seen at 200
        robots over 4 hosts). A new reader is announced again; the run has not begun, so nothing of it changes."""
        if self.announces == 0:
            self.silent_checks = self.silent_checks + 1 if self.step_sub.get_publisher_count() >= 1 else 0
            if self.silent_checks >= RENEW_SILENT_CHECKS:
                old, self.step_sub = self.step_sub, self._step_subscription()
                self.node.destroy_subscription(old)
                self.silent_checks, self.renewed = 0, self.renewed + 1
                self.node.get_logger().warning("lockstep: no announce heard from a matched world Step writer: "
                                               "the Step reader made anew")
            return
        for n in self.members:
            n.frames.take(None)
            if n.frames.seen_any:
                continue
            mark = self.frame_marks.setdefault(n.robot_id, self.announces)
            if self.announces - mark >= RENEW_ANNOUNCES:
                n.renew_frames()
                self.frame_marks[n.robot_id], self.renewed = self.announces, self.renewed + 1
                n.get_logger().warning(f"lockstep: no sensor frame in {self.announces - mark} announces: the frame "
                                       "reader made anew")

    def _announce(self, m: Step) -> None:
        self.announces += 1
        self.fanout.subscribe()
        ids, heard, ready = set(m.robot_ids), set(m.hello_ids), set(m.ready_ids)
        for n in self.members:
            if n.robot_id not in ids:
                continue
            if n.robot_id not in heard:
                self.send_start(StepCommand(robot_id=n.robot_id, period=0, phase=StepCommand.HELLO, process_id=self.pid))
                self.hellos += 1
            if m.robot_processes:
                self.last_announce = (len(ids), int(m.robot_processes) + int(m.listeners))
            if (m.robot_processes and n.robot_id not in ready
                    and self.ready(n, len(ids), int(m.robot_processes) + int(m.listeners))):
                self.send_start(StepCommand(robot_id=n.robot_id, period=m.period, phase=StepCommand.READY,
                                            process_id=self.pid))
                if n.robot_id not in self.matched:  # its discovery time (bench/bench_hosts.py reads it)
                    self.matched.add(n.robot_id)
                    n.get_logger().info(f"lockstep: ready {time.monotonic() - self.joined[n.robot_id]:.2f} wall s "
                                        "after it was made (its frames, swarm readers and writers matched)")

    def ready(self, n, robots: int, processes: int) -> bool:
        """Node n can take part: its frames arrive, the process's swarm readers have matched every robot's
        writers and its own writers the readers of every robot process and listener (`processes` in all)."""
        return not self.waiting_for(n, robots, processes)

    def waiting_for(self, n, robots: int, processes: int) -> str:
        """What node n still waits for before it is ready ('' when nothing): the start-up log names it."""
        n.frames.take(None)
        if not n.frames.seen_any:
            return f"robot {n.robot_id}: no sensor frame from the world yet"
        short = [f"{t.name} writers {sub.get_publisher_count()}/{robots}"
                 for t, sub in zip(self.fanout.topics, self.fanout.subscriptions) if sub.get_publisher_count() < robots]
        if not self.fanout.subscriptions:
            short.append("swarm readers not yet open")
        short += [f"{p.topic_name} readers {p.get_subscription_count()}/{processes}"
                  for p in (n.pose_pub, n.chirp_pub, n.deposit_pub) if p.get_subscription_count() < processes]
        if self.batch_pub.get_subscription_count() < 1:  # the world's: a period's answers go there
            short.append(f"{BATCH_TOPIC} readers 0/1")
        return f"robot {n.robot_id}: matched " + ", ".join(short) if short else ""

    # --- a period -------------------------------------------------------------------------------
    def send(self, m: StepCommand) -> None:
        self.pub.publish(signing.sign(self.key, m))

    def send_start(self, m: StepCommand) -> None:
        """A HELLO or READY: one the writer cannot take now (its history full of samples the world has not
        acknowledged yet: 1000 robots saying HELLO at once) is said again at the next announce."""
        try:
            self.send(m)
        except RCLError:
            self.start_send_failures += 1
            if self.start_send_failures == 1:
                self.node.get_logger().warning("lockstep: a HELLO or READY could not be sent now (the StepCommand "
                                               "writer is full); it is said again at the next announce")

    def _on_step(self, m: Step) -> None:
        if reason := signing.lockstep_reject_reason(self.key, m):  # not the world's: no effect, counted
            self.node.hood.reject(reason)
            return
        if m.announce:
            if not self.started:
                self._announce(m)
            return
        if m.stop:
            if not self.stopped:
                self.stopped = True
                for n in self.members:
                    n.get_logger().info(f"lockstep: the world ended the run at period {m.period}")
            return
        k = int(m.period)
        if k < self.next_period:
            return  # a repeat
        self.started = True
        self.next_period = k + 1
        live = set(m.robot_ids)
        mine = [n for n in self.members if n.robot_id in live]
        if not mine:
            return  # this process's robots have left the run
        t = k * self.period
        deadline = time.monotonic() + self.wait
        frames = {}
        # a signal ends the wait at once: a process told to stop while its neighbours' last messages are
        # still missing (their host stopped first) would otherwise wait out lockstep_wait, past the launcher's
        # SIGKILL, and lose its summary
        alive = self.node.context.ok
        for n in mine:
            poll_until(lambda n=n: n.frames.take(k) is not None, deadline, alive)
            frames[n.robot_id] = n.frames.take(k)  # the frame it holds, if it came
        ids = list(m.counted_ids)
        totals = list(zip(m.states_sent, m.chirps_sent, m.deposits_sent))

        def complete() -> bool:
            self.fanout.collect()
            return not self.fanout.inbox.missing(ids, totals)
        poll_until(complete, deadline, alive)
        if not alive():
            return  # stopped by a signal: no answer is needed any more
        missing = self.fanout.inbox.missing(ids, totals)
        lost_frames = [rid for rid, f in frames.items() if f is None]
        if missing or lost_frames:
            self.gaps += 1
            mine[0].get_logger().warning(
                f"lockstep period {k}: went on after {self.wait:g} wall s without "
                + (f"{sum(missing.values())} swarm messages of robots {sorted(missing)}" if missing else "")
                + (f"{'; ' if missing else ''}the sensor frames of robots {lost_frames}" if lost_frames else ""))
        for n in mine:
            n.lockstep_frame(frames[n.robot_id], t)  # positions first: the screen reads them
        self.fanout.deliver(round(t * NS))
        self.send_batch(k, [n.lockstep_tick(k, t) for n in mine])

    def send_batch(self, k: int, cmds: list[StepCommand]) -> None:
        """The period's COMMAND answers of this process's nodes, in one StepCommands (ascending robot id)."""
        b = StepCommands(period=k, process_id=self.pid)
        b.robot_ids = [c.robot_id for c in cmds]
        b.v, b.omega = [c.v for c in cmds], [c.omega for c in cmds]
        b.states_sent = [c.states_sent for c in cmds]
        b.chirps_sent = [c.chirps_sent for c in cmds]
        b.deposits_sent = [c.deposits_sent for c in cmds]
        b.link_count = [len(c.link_other) for c in cmds]
        if any(b.link_count):
            b.link_other = [o for c in cmds for o in c.link_other]
            b.link_attach = [bool(a) for c in cmds for a in c.link_attach]
            b.link_hinge = [bool(h) for c in cmds for h in c.link_hinge]
        self.batch_pub.publish(signing.sign(self.key, b))
