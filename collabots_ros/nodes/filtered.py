"""The swarm subscriptions of the robot nodes of one process, and the neighbour filter in front of them.

Default (content_filter false): one set of raw subscriptions per process, shared by its robot nodes
(FanOut). Each sample is taken once per process, however many robot nodes the process holds; its sender
id and position (id, x, y: the same leading fields of RobotState, Chirp and PheromoneDeposit) are read from
the raw CDR bytes; a node skips its own echo unread, a node beyond whose comm_range (from its latest
position) the sender is counts it as outside, and the sample is deserialised once, for the nodes within
range, each of which then checks it and counts it as delivered. With one subscription per node instead, a process of K nodes took every sample
K times through its one Python executor and, at K = 20, fell behind and lost best-effort samples
(docs/scaling.md). Each node keeps its own box, counters and callbacks: what it hears does not depend on
how many nodes share its process.

The subscriptions take serialized bytes (raw) and deserialise them here: a sample that fails to
deserialise inside rmw's take is never removed from the reader, so the executor takes it again forever
(a robot wedged in Executor._take_subscription, Fast CDR throwing in read_encapsulation; reproduced by
test/runtime/test_runtime_flood.py). Raw, a sample larger than any bounded swarm message or one that
does not deserialise is refused before a callback sees it, and counted through on_reject.

poll true (the robot's `poll_inputs`): the subscriptions are in a `Polled` callback group
(collabots_ros.nodes.polled) and are drained at each control tick (`poll()`) instead of waking the executor
for each sample; their histories are POLL_DEPTH_FACTOR times deeper, as a tick's worth of samples queues.

content_filter true: each node has its own DDS content-filtered subscriptions (MovingFilter), lossy with
these Fast DDS wheels once more than about six writers and readers share a topic (docs/scaling.md). Moving
the filter box never calls set_content_filter on a live subscription: that races with the reception
threads evaluating the old filter and aborts the process ("pure virtual method called", exit -6, or a
SIGSEGV); bench/cft_stress.py reproduces it. Instead a new box is a new set of subscriptions; the old set
keeps delivering for `grace` seconds, until remote writers have matched the new readers, and is then
destroyed. Messages inside both boxes during that overlap arrive twice: receivers de-duplicate (deposit
ids, chirp (sender, origin, seq), pose is latest-wins). The position read and the distance check stay
behind the DDS filter.
"""
from __future__ import annotations

import copy
import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.subscription_content_filter_options import ContentFilterOptions

from collabots_ros.trust.neighbourhood import FILTER_EXPRESSION, FilterBox
from collabots_ros.nodes.polled import Polled, polled_subscription, take_raw
from collabots_ros.wire import MAX_FRAME_ID, sender

# above the largest bounded swarm message (PheromoneDeposit, about 20.6 KB: docs/messages.md)
MAX_SAMPLE_BYTES = 32 * 1024
DRAIN_MAX = 256  # samples a shared subscription takes per executor callback, beyond the one it was called for
POLL_DEPTH_FACTOR = 4  # polled: histories this much deeper (a tick's samples queue until it; a late tick more)
POLL_MAX = 4096  # samples one poll takes per subscription at most (more can arrive while it drains)


def sender_position(data: bytes) -> tuple[float, float] | None:
    """(x, y) of a serialized swarm message, or None (see sender)."""
    got = sender(data)
    return None if got is None else got[1:]


@dataclass
class Topic:
    msg_type: Any
    name: str
    callback: Callable
    qos: Any


def _nothing(*_: Any) -> None:
    return None


@dataclass(eq=False)
class Member:
    """One robot node's share of its process's swarm subscriptions: its own box, callbacks and counters."""
    box: FilterBox
    callbacks: dict[str, Callable]  # topic name -> the node's callback
    on_reject: Callable[[str], None] = _nothing
    on_outside: Callable[[], None] = _nothing
    started: bool = False  # False until the first position: a node without one hears nothing
    fanout: FanOut | None = None
    own_id: int | None = None  # the node's own robot id: its own messages come back and are skipped unread
    filter_enabled: bool = field(default=True, init=False)  # no DDS filter asked: nothing to lose
    here: tuple[float, float] = field(default=(math.nan, math.nan), init=False)  # the latest own position

    def update(self, x: float, y: float) -> bool:
        """Call with each own position; True when the box was (re)centred on it."""
        self.here = (x, y)
        if self.started and not self.box.needs_update(x, y):
            return False
        self.box.recentre(x, y)
        if not self.started and self.fanout is not None:
            self.fanout.subscribe()
        self.started = True
        return True

    def poll(self) -> int:
        """Polled FanOut: take what its subscriptions hold, for every member (see FanOut.poll)."""
        return self.fanout.poll() if self.fanout is not None else 0

    def admits(self, who: tuple[int, float, float] | None) -> bool:
        """Whether a sample from `who` (sender id, x, y) may be deserialised for this node: not its own echo
        and not beyond comm_range of its latest position, the check the node makes after deserialising
        (counted as outside if beyond). Unreadable or non-finite: deserialise, and the node decides."""
        if who is None:
            return True
        rid, x, y = who
        if rid == self.own_id:
            return False
        hx, hy = self.here
        d = math.hypot(x - hx, y - hy)
        if not d > self.box.comm_range:  # within, or NaN somewhere: deserialised, then checked and counted
            return True
        self.on_outside()
        return False


def screen(data: bytes, msg_type: Any, name: str, members: list[Member]) -> None:
    """Hand one raw sample to each member whose box holds its sender, deserialised once; refuse and count an
    oversized or malformed one at each member it would have reached."""
    if len(data) > MAX_SAMPLE_BYTES:
        for m in members:
            m.on_reject("oversized sample")
        return
    who = sender(data)
    msg, malformed = None, False
    for m in [m for m in members if m.admits(who)]:
        if msg is None and not malformed:
            try:
                msg = deserialize_message(data, msg_type)
            except Exception:  # noqa: BLE001 - whatever rmw says, the sample is malformed
                malformed = True
        if malformed:
            m.on_reject("malformed sample")
        else:
            m.callbacks[name](msg)


def drain(sub: Any, topic: Topic, members: list[Member], limit: int = POLL_MAX) -> int:
    """Take the samples queued on a raw subscription (at most limit) and screen each for members."""
    for n in range(limit):
        data = take_raw(sub, topic.msg_type)
        if data is None:
            return n
        screen(data, topic.msg_type, topic.name, members)
    return limit


def deeper(qos: Any, factor: int) -> Any:
    """A copy of qos (a QoSProfile or a bare depth) with a history `factor` times deeper."""
    if isinstance(qos, int):
        return qos * factor
    qos = copy.copy(qos)
    qos.depth *= factor
    return qos


class FanOut:
    """One process's raw subscriptions to the swarm topics, shared by its robot nodes (its members).

    The subscriptions are made when the first member has a position, so after every node of the process
    has joined: each history is `depth x members` deep, holding what one subscription per node held.
    """

    def __init__(self) -> None:
        self.members: list[Member] = []
        self.topics: list[Topic] = []
        self.node: Node | None = None
        self.event_callbacks: Any = None
        self.subscriptions: list = []
        self.taken = 0  # samples taken, whatever their fate
        self.group: Polled | None = None  # polled: the subscriptions' callback group
        self.inbox = None  # lockstep (collabots_ros.lockstep.Inbox): samples are held until their period
        self.depth: int | None = None  # lockstep: the history depth of every subscription (none may be lost)

    def join(self, node: Node, topics: list[Topic], box: FilterBox,
             on_reject: Callable[[str], None] = _nothing, on_outside: Callable[[], None] = _nothing,
             event_callbacks: Any = None, poll: bool = False, own_id: int | None = None) -> Member:
        """A new member with these callbacks; the first member's node will hold the subscriptions (with the
        first member's event_callbacks: rclpy's SubscriptionEventCallbacks, None for its defaults). poll: the
        members take their samples by calling poll() (every member of a FanOut must say the same)."""
        if self.node is None:
            self.node, self.topics, self.event_callbacks = node, list(topics), event_callbacks
            self.group = Polled() if poll else None
        elif [t.name for t in topics] != [t.name for t in self.topics]:
            raise ValueError("every member of a FanOut subscribes to the same topics")
        elif poll != (self.group is not None):
            raise ValueError("every member of a FanOut polls, or none does")
        m = Member(box, {t.name: t.callback for t in topics}, on_reject, on_outside, fanout=self, own_id=own_id)
        self.members.append(m)
        return m

    def subscribe(self) -> None:
        if self.subscriptions or self.node is None:
            return
        factor = len(self.members) * (POLL_DEPTH_FACTOR if self.group is not None else 1)
        for i, t in enumerate(self.topics):
            qos = deeper(t.qos, factor)
            if self.depth is not None:
                qos.depth = self.depth
            if self.group is not None:
                sub = polled_subscription(self.node, self.group, t.msg_type, t.name, qos, self.event_callbacks)
            else:
                sub = self.node.create_subscription(t.msg_type, t.name, self._taker(t, i), qos, raw=True,
                                                    event_callbacks=self.event_callbacks)
            self.subscriptions.append(sub)

    def poll(self) -> int:
        """Polled: take every queued sample and hand it to the members; returns how many were taken. Any
        member may call it (at its tick): what has queued since the last call goes to all of them."""
        if self.inbox is not None:
            return self.collect()
        members = [m for m in self.members if m.started]
        n = sum(drain(sub, t, members) for t, sub in zip(self.topics, self.subscriptions))
        self.taken += n
        return n

    def collect(self) -> int:
        """Lockstep: take every queued sample into the inbox (counted, held until its period)."""
        n = 0
        for k, (t, sub) in enumerate(zip(self.topics, self.subscriptions)):
            for _ in range(POLL_MAX):
                data = take_raw(sub, t.msg_type)
                if data is None:
                    break
                n += 1
                if len(data) > MAX_SAMPLE_BYTES:
                    for m in self.members:
                        m.on_reject("oversized sample")
                elif not self.inbox.add(k, data):
                    for m in self.members:
                        m.on_reject("stamped outside the lockstep periods")
        self.taken += n
        return n

    def deliver(self, t_ns: int) -> int:
        """Lockstep: hand every held sample stamped before t_ns to the members, in the inbox's fixed order."""
        members = [m for m in self.members if m.started]
        due = self.inbox.due(t_ns)
        for h in due:
            t = self.topics[h.topic]
            screen(h.data, t.msg_type, t.name, members)
        return len(due)

    def _taker(self, topic: Topic, index: int) -> Callable[[bytes], None]:
        """The callback of self.subscriptions[index], the subscription to `topic`."""
        def take(data: bytes) -> None:
            members = [m for m in self.members if m.started]
            self.taken += 1
            screen(data, topic.msg_type, topic.name, members)
            # rclpy's executor takes one sample per subscription per pass over the whole wait set (every
            # entity of every node in the process): a shared reader fed by N senders falls behind and its
            # history overflows. Drain what has queued up meanwhile, bounded so that timers still run.
            self.taken += drain(self.subscriptions[index], topic, members, DRAIN_MAX)
        return take


class MovingFilter:
    """One node's own subscriptions on `topics`, DDS content-filtered on `box` and following it."""

    def __init__(self, node: Node, topics: list[Topic], box: FilterBox, grace: float = 1.0,
                 clock: Callable[[], float] = time.monotonic,
                 on_reject: Callable[[str], None] = _nothing, on_outside: Callable[[], None] = _nothing,
                 poll: bool = False, own_id: int | None = None):
        self.node, self.topics, self.box = node, topics, box
        self.group = Polled() if poll else None  # polled: poll() takes what the subscriptions hold
        self.member = Member(box, {t.name: t.callback for t in topics}, on_reject, on_outside, started=True,
                             own_id=own_id)
        self.grace, self.clock = grace, clock
        self.current: list = []
        self.retiring: list[tuple[float, list]] = []  # (destroy after, subscriptions)
        self.filter_enabled = True  # False once DDS reported a subscription without its filter

    @property
    def started(self) -> bool:
        return bool(self.current)

    def update(self, x: float, y: float) -> bool:
        """Call with each own position; (re)subscribes when needed. True if it did."""
        self._retire_expired()
        self.member.here = (x, y)
        if self.current and not self.box.needs_update(x, y):
            return False
        opts = ContentFilterOptions(filter_expression=FILTER_EXPRESSION, expression_parameters=self.box.recentre(x, y))
        if self.group is not None:
            new = [polled_subscription(self.node, self.group, t.msg_type, t.name, deeper(t.qos, POLL_DEPTH_FACTOR),
                                       content_filter_options=opts) for t in self.topics]
        else:
            new = [self.node.create_subscription(t.msg_type, t.name, self._taker(t), t.qos,
                                                 content_filter_options=opts, raw=True)
                   for t in self.topics]
        if not all(s.is_cft_enabled for s in new):
            self.filter_enabled = False
        if self.current:
            self.retiring.append((self.clock() + self.grace, self.current))
        self.current = new
        return True

    def _taker(self, topic: Topic) -> Callable[[bytes], None]:
        return lambda data: screen(data, topic.msg_type, topic.name, [self.member])

    def poll(self) -> int:
        """Polled: take what the current and the retiring subscriptions hold; returns how many."""
        self._retire_expired()
        return sum(drain(sub, t, [self.member])
                   for subs in [self.current] + [s for _, s in self.retiring] for t, sub in zip(self.topics, subs))

    def _retire_expired(self) -> None:
        now = self.clock()
        while self.retiring and self.retiring[0][0] <= now:
            _, subs = self.retiring.pop(0)
            for s in subs:
                self.node.destroy_subscription(s)
