"""The screen in front of a robot node's swarm callbacks, shared by both ways of subscribing
(collabots_ros.nodes.filtered's FanOut, collabots_ros.nodes.moving_filter's MovingFilter).

The subscriptions take serialized bytes (raw) and deserialise them here: a sample that fails to
deserialise inside rmw's take is never removed from the reader, so the executor takes it again forever
(a robot wedged in Executor._take_subscription, Fast CDR throwing in read_encapsulation; reproduced by
test/runtime/test_runtime_flood.py). Raw, a sample larger than any bounded swarm message or one that
does not deserialise is refused before a callback sees it, and counted through on_reject.

A sample's sender id and position are read from its raw CDR bytes (collabots_ros.wire); a node skips its own
echo unread, counts a sender beyond its comm_range as outside, and the sample is deserialised once, for the
nodes within range (Member.admits; the exact check and the rest are collabots_ros.trust's, after it).
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from collabots_ros.nodes.polled import take_raw
from collabots_ros.trust.neighbourhood import FilterBox
from collabots_ros.wire import sender

# above the largest bounded swarm message (PheromoneDeposit, about 20.6 KB: docs/messages.md)
MAX_SAMPLE_BYTES = 32 * 1024
DRAIN_MAX = 256  # samples a shared subscription takes per executor callback, beyond the one it was called for
POLL_DEPTH_FACTOR = 4  # polled: histories this much deeper (a tick's samples queue until it; a late tick more)
POLL_MAX = 4096  # samples one poll takes per subscription at most (more can arrive while it drains)
# members from which lockstep's delivery checks the range of all at once (screen_all): below, numpy's overhead
# costs more than the loop (bench/bench_screen.py: 0.75-0.8x at 12-25 members, 0.93x at 50, 1.13x at 100,
# 1.66x at 125 of 1000 robots, 3.1x at 500)
SCREEN_ALL_FROM = 64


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


def ignore(*_: Any) -> None:
    return None


@dataclass(eq=False)
class Member:
    """One robot node's share of its process's swarm subscriptions: its own box, callbacks and counters."""
    box: FilterBox
    callbacks: dict[str, Callable]  # topic name -> the node's callback
    on_reject: Callable[[str], None] = ignore
    on_outside: Callable[..., None] = ignore  # called with the count (1 when omitted) of senders beyond range
    started: bool = False  # False until the first position: a node without one hears nothing
    fanout: Any = None  # the FanOut it shares (collabots_ros.nodes.filtered), None for a MovingFilter's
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
    hand(data, msg_type, name, [m for m in members if m.admits(who)])


def hand(data: bytes, msg_type: Any, name: str, reached: list[Member]) -> None:
    """A sample to the members it reaches, deserialised once (for none, never); refused as malformed at each
    when it does not deserialise."""
    msg, malformed = None, False
    for m in reached:
        if msg is None and not malformed:
            try:
                msg = deserialize_message(data, msg_type)
            except Exception:  # noqa: BLE001 - whatever rmw says, the sample is malformed
                malformed = True
        if malformed:
            m.on_reject("malformed sample")
        else:
            m.callbacks[name](msg)


def screen_all(samples: list[tuple[bytes, Any, str]], members: list[Member]) -> None:
    """screen() for many samples (data, msg_type, topic name) at once, in their order: the same deliveries,
    rejections and outside counts, with the range check over every member at once (numpy). The members'
    positions are read once, so nothing delivered may move a member (lockstep: frames before delivery)."""
    if not members:
        return
    here = np.array([m.here for m in members], dtype=float).reshape(-1, 2)
    reach = np.array([m.box.comm_range for m in members], dtype=float)
    own = np.array([-1 if m.own_id is None else m.own_id for m in members], dtype=np.int64)
    outside = np.zeros(len(members), dtype=np.int64)
    for data, msg_type, name in samples:
        if len(data) > MAX_SAMPLE_BYTES:
            for m in members:
                m.on_reject("oversized sample")
            continue
        who = sender(data)
        if who is None:
            hand(data, msg_type, name, members)
            continue
        rid, x, y = who
        far = np.hypot(here[:, 0] - x, here[:, 1] - y) > reach  # NaN: not far (deserialised, then checked)
        echo = own == rid
        outside += far & ~echo
        hand(data, msg_type, name, [members[i] for i in np.flatnonzero(~(far | echo)).tolist()])
    for m, n in zip(members, outside.tolist()):
        if n:
            m.on_outside(n)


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
