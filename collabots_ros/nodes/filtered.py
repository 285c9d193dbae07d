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

poll true (the robot's `poll_inputs`): the subscriptions are in a `Polled` callback group
(collabots_ros.nodes.polled) and are drained at each control tick (`poll()`) instead of waking the executor
for each sample; their histories are POLL_DEPTH_FACTOR times deeper, as a tick's worth of samples queues.

Each sample goes through collabots_ros.nodes.screen (the size guard, the sender read from the raw bytes, one
deserialisation). content_filter true: each node has its own DDS content-filtered subscriptions instead
(collabots_ros.nodes.moving_filter).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from collabots_ros.nodes.polled import Polled, polled_subscription, take_raw
from collabots_ros.nodes.screen import (
    DRAIN_MAX,
    MAX_SAMPLE_BYTES,
    POLL_DEPTH_FACTOR,
    POLL_MAX,
    SCREEN_ALL_FROM,
    Member,
    Topic,
    ignore,
    deeper,
    drain,
    screen,
    screen_all,
)
from collabots_ros.trust.neighbourhood import FilterBox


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
             on_reject: Callable[[str], None] = ignore, on_outside: Callable[[], None] = ignore,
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
        if len(members) >= SCREEN_ALL_FROM:
            screen_all([(h.data, self.topics[h.topic].msg_type, self.topics[h.topic].name) for h in due], members)
            return len(due)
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
