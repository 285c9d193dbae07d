"""The loop functions of a run (as ARGoS calls them): on every ground-truth sample the kills due and the stop
rules (--until-formed, --until-reached, the duration, an experiment's own), and between samples the processes
that exited, the kills carried out, the wedge watch (and restarts), progress lines and the world's clock."""
from __future__ import annotations

import math
import re
import signal
import time
from collections.abc import Callable

from collabots_ros.behaviour.perception import Layer
from collabots_ros.launcher.children import RunChildren

LAYER_NAMES = tuple(layer.name.lower() for layer in Layer)  # avoid, wander, guided, ... as in the Layer enum
# wall s a restarted robot process gets to import, match its peers and publish before it is watched again
RESTART_GRACE = 20.0
# lockstep start-up: wall s (plus per robot) with no new HELLO or READY before the processes of the robots
# still missing are restarted, once each (a frozen process, or one whose DDS endpoints never matched)
START_STALL, START_STALL_PER_ROBOT = 30.0, 0.5


class LoopFunctions:
    def __init__(self, children: RunChildren, say: Callable[[str], None]):
        self.children, self.plan, self.config, self.say = children, children.plan, children.config, say
        self.wedged: set[int] = set()
        self.restarted: dict[int, float] = {}  # robot -> wall time its process was last restarted
        self.start_restarted: set[int] = set()  # robots whose process was restarted before the first period
        self.stop_reason = ""
        self.reached: dict[int, float] = {}  # robot id -> sim s it first reached the target area
        self.stop_when = None  # an experiment's own end: callable(Measurement) -> reason, or None to go on
        self.kill_times: list[tuple[int, float]] = []
        # kills decided on a sample, for the loop to carry out: (robot, sim s, the lockstep period it answers last)
        self.kill_queue: list[tuple[int, float, int]] = []
        self.held_since: float | None = None  # --until-formed: since when Δ has held the target
        self.killed: set[int] = set()  # robots killed on purpose (--kill): the measurement leaves them out
        self.node = None  # the MeasureNode (attach)
        self.topo = self.target = None

    def attach(self, node, topo, target) -> None:
        """The measurement node whose samples drive the loop, the topology it scores and the target."""
        self.node, self.m, self.topo, self.target = node, node.m, topo, target

    def on_sample(self, s) -> tuple[list[int], bool]:
        """The loop functions, on every ground-truth sample (in sample order: in lockstep the world waits for
        the answer, so the run stops and robots leave at the same sim time whatever the machine does): kills
        due, the stop rules. Returns the robots that leave the run now, and whether it ends."""
        a, m, robot_children = self.config, self.m, self.children.robot_children
        leave: list[int] = []
        for rid, t_kill in a.kills:
            if rid not in self.killed and s.t >= t_kill:
                self.killed.add(rid)
                self.kill_times.append((rid, s.t))
                self.kill_queue.append((rid, s.t, self.node.period))
                child = robot_children.get(rid)
                leave += [i for i, c in robot_children.items() if c is child] if child is not None else [rid]
        if not self.stop_reason:
            self.stop_reason = self._stop_rule(s, m)
        return leave, bool(self.stop_reason)

    def _stop_rule(self, s, m) -> str:
        a = self.config
        # a fault run stops at a perimeter of the survivors only: not before its last kill
        if a.until_formed and len(self.killed) >= len(a.kills):
            if s.delta >= a.target_ordering:
                self.held_since = s.t if self.held_since is None else self.held_since
                if s.t - self.held_since >= a.hold:
                    return f"perimeter formed (Δ >= {a.target_ordering:g})"
            else:
                self.held_since = None
        reach = self.plan.ring + self.topo.tolerance_r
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

    def spin(self, ex, died: list[str], signalled: Callable[[], int]) -> None:
        """Run until a stop rule, a signal or a process's end says so (self.stop_reason)."""
        a, m, node = self.config, self.m, self.node
        next_progress = 0.0
        clock_seen = None  # (sim time, wall time) the world's clock was last seen to move
        while not signalled() and not self.stop_reason:
            ex.spin_once(timeout_sec=0.1)
            self._exits(died)
            if self.stop_reason:
                break
            # decided on a sample (on_sample); in lockstep the robot answers that period first, so the
            # process is stopped once the world has moved past it
            while self.kill_queue and (a.free_running or a.robots_only or node.step_period > self.kill_queue[0][2]):
                rid, t_kill, _ = self.kill_queue.pop(0)
                self.children.kill(rid, t_kill, self.say)
            self.watch_wedged(m, self.killed)
            self.watch_start()
            s = m.last
            if s is not None and s.t >= next_progress:
                next_progress = s.t + a.progress
                self._progress(s)
            if (a.robots_only or a.measure_only) and m.sim_time > 0:
                now = time.monotonic()
                if clock_seen is None or m.sim_time > clock_seen[0]:
                    clock_seen = (m.sim_time, now)
                elif now - clock_seen[1] > a.world_timeout:
                    self.stop_reason = f"the world's clock stopped (nothing for {a.world_timeout:g} wall s)"
            if self.stop_reason:
                break
        if signalled() and not self.stop_reason:
            self.stop_reason = ("interrupted (SIGTERM)" if signalled() == signal.SIGTERM
                                else "interrupted (Ctrl-C)")

    def _exits(self, died: list[str]) -> None:
        """The processes that exited since the last turn: the world's end of its run, a lockstep world that named
        robots that stopped answering, or a process that died (the others go on)."""
        ch = self.children
        for c in ch.procs.unexpected_exits():
            c.expected_exit = True  # report once
            if c is ch.world and c.proc.returncode == 0:
                # it ran its duration (duration + 5 sim s) before our samples got there: a loaded machine
                self.stop_reason = "the world ended its run"
                continue
            if c is ch.world and c.proc.returncode == 3 and (ids := unanswered(c.log_tail(5))):
                # lockstep: a live robot stopped answering; the world ended the run and named it
                self.wedged.update(ids)
                self.stop_reason = f"robots {sorted(ids)} stopped answering the world (lockstep)"
                self.say("swarm: " + next(ln for ln in c.log_tail(5).splitlines() if "did not answer" in ln))
                continue
            died.append(f"{c.name} (exit {c.proc.returncode})")
            # lockstep: the world must not wait for robots that are gone
            self.node.leave([i for i, rc in ch.robot_children.items() if rc is c and i not in self.killed])
            self.say(f"swarm: {c.name} exited unexpectedly with code {c.proc.returncode}; "
                     f"the others go on. Last lines:\n{c.log_tail(5)}")
            if c is ch.world and (ids := not_ready(c.log_tail(5))):
                # lockstep start-up: what the robots it named saw of the world and each other
                for rc in ch.processes_of(ids):
                    self.say(f"  {rc.name}'s last lines:\n{rc.log_tail(3)}")
            if c is ch.world:
                self.stop_reason = "the world exited"
            if c is ch.ds_child:
                self.stop_reason = "the discovery server exited (is its port free?)"

    def _progress(self, s) -> None:
        m = self.m
        layers = m.layer_counts()
        lc = " ".join(f"{name}={layers.get(k, 0)}" for k, name in enumerate(LAYER_NAMES))
        alive = self.children.alive_robot_processes()
        self.say(f"  sim {s.t:6.1f} s | rtf {m.rtf:4.2f} | robot procs {alive:2d} "
                 f"| Δ {s.delta:4.2f} | |V| {s.v_mag:.3f} m/s ({s.v_norm:.2f} of v_max) "
                 f"| speed {s.speed:.3f} | {lc}"
                 + (f" | wedged {sorted(self.wedged)}" if self.wedged else ""))

    def watch_wedged(self, m, killed: set[int]) -> None:
        """A robot process alive but silent (no RobotState for wedged_after sim s): report each robot once, by
        id, and with --restart-wedged restart its process once per wedge (a process of several silent robots
        too), its log kept: the new process's lines follow a marker line in the same file."""
        a, robot_children = self.config, self.children.robot_children
        if m.sim_time <= a.wedged_after:
            return
        now = time.monotonic()
        live = [i for i in self.plan.ids if i not in killed and robot_children[i].alive()
                and now - self.restarted.get(i, -math.inf) > RESTART_GRACE]
        silent = m.silent(live, a.wedged_after)
        for rid in silent:
            if rid not in self.wedged:
                child = robot_children[rid]
                self.wedged.add(rid)
                self.say(f"swarm: robot {rid} ({child.name}, pid {child.pid}) is alive but silent since sim "
                         f"{m.last_heard.get(rid, 0.0):.1f} s: wedged")
        if not a.restart_wedged:
            return
        for child in self.children.processes_of(silent):
            group = self.children.group_of(child)
            self.say(f"swarm: restarting {child.name} (pid {child.pid}, robots {ids_text(group)}); its log "
                     f"goes on in {child.log_path} after a restart line")
            self.children.restart(child, lambda c: (
                f"restarted by the launcher at sim {m.sim_time:.1f} s: pid {c.pid} (robots {ids_text(group)}) "
                f"was alive but silent; exit {c.proc.returncode}; the new process follows"))
            for i in group:
                self.restarted[i] = now

    def watch_start(self) -> None:
        """Lockstep, before the first period: when the world's announces have shown no new HELLO or READY for
        START_STALL (+ per robot) wall s, restart the processes of the robots missing, once each; the world
        forgets their HELLO and checks every READY again. The run has not begun, so nothing of it changes."""
        node, ch = self.node, self.children
        if node.step_period >= 0 or node.start_seen is None or self.config.free_running:
            return
        hello, ready, ids, since = node.start_seen
        # nobody heard yet: not one process's fault (discovery, the world); the world's start_timeout says so
        if not hello or time.monotonic() - since < START_STALL + START_STALL_PER_ROBOT * len(ids):
            return
        missing = [i for i in ids if i not in ready and i in ch.robot_children and i not in self.start_restarted]
        for child in ch.processes_of(missing):
            if not child.alive():
                continue
            group = ch.group_of(child)
            self.say(f"swarm: lockstep start-up stalled: robots {ids_text([i for i in group if i in missing])} "
                     f"not ready ({ids_text([i for i in group if i not in hello]) or 'none'} without a HELLO); "
                     f"restarting {child.name} (pid {child.pid}). Its last lines:\n{child.log_tail(2)}")
            ch.restart(child, lambda c: (f"restarted by the launcher before the first period: pid {c.pid} "
                                         f"(robots {ids_text(group)}) held the start-up; exit {c.proc.returncode}"))
            node.leave(group)  # before the first period: the world forgets their HELLO
            self.start_restarted.update(group)
        node.start_seen = (hello, ready, ids, time.monotonic())  # the stall is counted again from now


def _named(log: str, what: str) -> set[int]:
    m = re.search(rf"robots \[([\d, ]*)\] {what}", log)
    return {int(x) for x in m.group(1).split(",") if x.strip()} if m else set()


def unanswered(log: str) -> set[int]:
    """The robots a lockstep world named when it ended the run ("robots [3, 7] did not answer period ...")."""
    return _named(log, "did not answer")


def not_ready(log: str) -> set[int]:
    """The robots a lockstep world named when no first period came ("robots [1] not ready within ...")."""
    return _named(log, "not ready within")


def ids_text(ids: list[int]) -> str:
    runs: list[str] = []
    for i in ids:
        if runs and runs[-1].split("-")[-1] == str(i - 1):
            runs[-1] = f"{runs[-1].split('-')[0]}-{i}"
        else:
            runs.append(str(i))
    return ",".join(runs)
