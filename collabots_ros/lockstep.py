"""Lockstep: the simulator's clock as a barrier over DDS (docs/lockstep.md). Pure: no rclpy.

The world advances from control period k to k+1 only when every live robot has answered period k. A
robot computes period k from its sensors at the start of k (one SensorFrame) and from exactly the swarm
messages every sender published in the periods before k, taken in a fixed order. This module holds the
bookkeeping of both sides; nodes/lockstep.py and nodes/world.py are the ROS shells around it.

- `Inbox` (robot process): every raw swarm sample it takes, counted per (topic, sender) and held until the
  period it belongs to (its header stamp), then handed out sorted by (stamp, topic, sender), in each
  sender's own order. A Step says how many messages each robot had published before the period; the inbox
  says which of them have not arrived yet.
- `Barrier` (world): the live robots of the period, their answers, the running totals of what each sent,
  and the robots that leave.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from collabots_ros.wire import NS, sender, stamp_ns

N_TOPICS = 3  # the swarm topics in count order: RobotState, Chirp, PheromoneDeposit
OBSERVER = 0xFFFFFFFF  # StepCommand.OBSERVER: the measurement's answers
AHEAD_NS = 5 * NS  # a sample stamped up to this far ahead is held until its period (a tool injecting on /clock)
ANNOUNCE = 0xFFFFFFFF  # SensorFrame.period of the frames sent while the world waits for its robots


def period_ns(t: float) -> int:
    return round(t * NS)


@dataclass
class Held:
    stamp: int
    topic: int
    sender: int
    arrival: int
    data: bytes


@dataclass
class Inbox:
    """One process's swarm samples between their arrival and the period they belong to."""
    period: int  # ns of one control period: a sample stamped beyond the next period is not a robot's
    received: list[Counter] = field(default_factory=lambda: [Counter() for _ in range(N_TOPICS)])
    held: list[Held] = field(default_factory=list)
    arrivals: int = 0
    refused: int = 0  # samples stamped where no robot's can be (before the last period handed out, or far ahead)
    handed_to: int = -1  # stamp (ns) of the last period whose earlier samples were handed out

    def add(self, topic: int, data: bytes) -> bool:
        """Take one raw sample of swarm topic `topic`; False if it cannot belong to any robot's period (it is
        dropped: a sender stamping in a period already computed, or far in the future)."""
        who, stamp = sender(data), stamp_ns(data)
        if who is not None:
            self.received[topic][who[0]] += 1
        if stamp is None or who is None:
            stamp = self.handed_to + 1  # unreadable: handed out with the next period, to be refused there
        elif stamp < self.handed_to or stamp > max(self.handed_to, 0) + max(2 * self.period, AHEAD_NS):
            self.refused += 1
            return False
        self.arrivals += 1
        self.held.append(Held(stamp, topic, who[0] if who else -1, self.arrivals, data))
        return True

    def missing(self, ids, totals) -> dict[int, int]:
        """Robots whose messages published before the period have not all arrived: id -> how many are missing.
        totals[k] = (states, chirps, deposits) sent by ids[k] (the Step's counts)."""
        out = {}
        for rid, sent in zip(ids, totals):
            n = sum(max(0, int(c) - self.received[t][rid]) for t, c in enumerate(sent))
            if n:
                out[rid] = n
        return out

    def due(self, t_ns: int) -> list[Held]:
        """The samples stamped before t_ns, in the fixed order (stamp, topic, sender, then as each sender sent
        them: one writer's samples arrive in its order); the rest stay."""
        now = [h for h in self.held if h.stamp < t_ns]
        self.held = [h for h in self.held if h.stamp >= t_ns]
        self.handed_to = t_ns
        now.sort(key=lambda h: (h.stamp, h.topic, h.sender, h.arrival))
        return now


@dataclass
class Command:
    robot_id: int
    v: float
    omega: float
    sent: tuple[int, int, int]
    links: list[tuple[int, bool, bool]]  # (other, attach, hinge)


@dataclass
class Barrier:
    """The world's side: who must answer period k, their answers, what each has sent so far."""
    live: list[int]
    observers: int = 0
    period: int = 0
    sent: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    commands: dict[int, Command] = field(default_factory=dict)
    observed: int = 0  # observer answers to this period
    observer_due: bool = False  # this period waits for the observers too (the measurement's samples)
    stop: bool = False
    leaving: set[int] = field(default_factory=set)  # gone now (a process that died): nobody waits for them
    leaving_after: set[int] = field(default_factory=set)  # leave once this period is done (--kill): they answer it

    def __post_init__(self) -> None:
        self.live = sorted(self.live)
        for rid in self.live:
            self.sent.setdefault(rid, (0, 0, 0))

    def counted(self) -> list[int]:
        """Every robot that has taken part: what each sent stays part of the record after it left."""
        return sorted(self.sent)

    def totals(self) -> list[tuple[int, int, int]]:
        return [self.sent[rid] for rid in self.counted()]

    def offer(self, period: int, robot_id: int, command: Command | None = None,
              remove: list[int] | None = None, stop: bool = False) -> bool:
        """An answer; False when it is not one this period waits for (late, early, unknown or repeated)."""
        if period != self.period:
            return False
        if robot_id == OBSERVER:
            self.observed += 1
            self.leaving_after.update(int(r) for r in (remove or []) if int(r) in self.sent)
            self.stop = self.stop or stop
            return True
        if robot_id not in self.live or robot_id in self.commands or command is None:
            return False
        self.commands[robot_id] = command
        return True

    def waiting_for(self) -> list[int]:
        """Robots (and OBSERVER) that have not answered yet, robots that leave not among them."""
        out = [r for r in self.live if r not in self.commands and r not in self.leaving]
        if self.observer_due and self.observed < self.observers:
            out.append(OBSERVER)
        return out

    def complete(self) -> bool:
        return not self.waiting_for()

    def close(self) -> list[Command]:
        """End the period: the commands in robot id order; the leavers gone from the next period on (a robot
        told to leave after this period has answered it: its command is applied and what it sent counted)."""
        out = [self.commands[r] for r in self.live if r in self.commands and r not in self.leaving]
        for c in out:
            self.sent[c.robot_id] = c.sent
        self.live = [r for r in self.live if r not in self.leaving and r not in self.leaving_after]
        self.leaving_after = set()
        self.commands, self.observed, self.period = {}, 0, self.period + 1
        return out

    def remove(self, ids) -> None:
        """Robots that leave now (the world's own timeout): nobody waits for them any more."""
        self.leaving.update(int(r) for r in ids)
