"""The swarm subscriptions of one robot, content-filtered on sender position, following the robot.

Moving the filter box never calls set_content_filter on a live subscription: with these Fast DDS
wheels that races with the reception threads evaluating the old filter and aborts the process
("pure virtual method called", exit -6, or a SIGSEGV); bench/cft_stress.py reproduces it (8-12 deaths
a minute among 6 processes re-filtering at 10 Hz; none with static filters). Instead a new box is a
new set of subscriptions; the old set keeps delivering for `grace` seconds, until remote writers have
matched the new readers, and is then destroyed. Messages inside both boxes during that overlap arrive
twice: receivers de-duplicate (deposit ids, chirp (sender, origin, seq), pose is latest-wins).

The subscriptions take serialized bytes (raw) and deserialise them here: a sample that fails to
deserialise inside rmw's take is never removed from the reader, so the executor takes it again forever
(a robot wedged in Executor._take_subscription, Fast CDR throwing in read_encapsulation; reproduced by
test/runtime/test_runtime_flood.py). Raw, a sample larger than any bounded swarm message or one that
does not deserialise is refused before a callback sees it, and counted through on_reject.

Before deserialising, the sender position (x, y: the same leading fields of RobotState, Chirp and
PheromoneDeposit) is read from the raw CDR bytes and a sender outside the box is dropped and counted
(on_outside): most of what a robot receives in a large swarm is far away, and reading two doubles costs
a fraction of building the message. This is the whole neighbour filter when DDS content filters are off
(the default: with these Fast DDS wheels a content-filtered reader loses most samples once more than about
six writers and readers share a topic, docs/benchmarks.md), and a second check behind them when on.
"""
from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.subscription_content_filter_options import ContentFilterOptions

from collabots_ros.neighbourhood import FILTER_EXPRESSION, FilterBox

# above the largest bounded swarm message (PheromoneDeposit, about 20.6 KB: docs/messages.md)
MAX_SAMPLE_BYTES = 32 * 1024
MAX_FRAME_ID = 65  # Header.frame_id is string<=64, plus its NUL


def sender_position(data: bytes) -> tuple[float, float] | None:
    """(x, y) of a serialized swarm message (Header, uint32 id, float64 x, float64 y, ...), or None when the
    bytes are not plain CDR (XCDR1) of that shape: the full deserialisation then decides."""
    if len(data) < 24 or data[0] != 0 or data[1] not in (0, 1):
        return None
    order = "<" if data[1] == 1 else ">"
    n = struct.unpack_from(order + "I", data, 12)[0]  # frame_id length, after the stamp (payload offset 8)
    if n > MAX_FRAME_ID:
        return None
    p = (12 + n + 3) & ~3  # payload offset of the uint32 id (4-aligned), after the frame_id's chars
    p = (p + 4 + 7) & ~7  # x: float64, 8-aligned in XCDR1
    if len(data) < 4 + p + 16:
        return None
    return struct.unpack_from(order + "dd", data, 4 + p)


@dataclass
class Topic:
    msg_type: Any
    name: str
    callback: Callable
    qos: Any


class MovingFilter:
    """Subscriptions on `topics` that admit only senders inside `box` (or everything, filter off)."""

    def __init__(self, node: Node, topics: list[Topic], box: FilterBox, use_filter: bool = True,
                 grace: float = 1.0, clock: Callable[[], float] = time.monotonic,
                 on_reject: Callable[[str], None] = lambda reason: None,
                 on_outside: Callable[[], None] = lambda: None):
        self.node, self.topics, self.box, self.use_filter = node, topics, box, use_filter
        self.on_reject, self.on_outside = on_reject, on_outside
        self._callbacks = [self._guarded(t) for t in topics]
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
        if self.current and not self.box.needs_update(x, y):
            return False
        params = self.box.recentre(x, y)
        if self.current and not self.use_filter:
            return False  # the box moved; the subscriptions stay (it is only read from raw samples here)
        opts = (ContentFilterOptions(filter_expression=FILTER_EXPRESSION, expression_parameters=params)
                if self.use_filter else None)
        new = [self.node.create_subscription(t.msg_type, t.name, cb, t.qos, content_filter_options=opts, raw=True)
               for t, cb in zip(self.topics, self._callbacks)]
        if self.use_filter and not all(s.is_cft_enabled for s in new):
            self.filter_enabled = False
        if self.current:
            self.retiring.append((self.clock() + self.grace, self.current))
        self.current = new
        return True

    def _guarded(self, topic: Topic) -> Callable[[bytes], None]:
        def take(data: bytes) -> None:
            if len(data) > MAX_SAMPLE_BYTES:
                self.on_reject("oversized sample")
                return
            pos = sender_position(data)
            if pos is not None and self.box.cx == self.box.cx and not self.box.contains(*pos):  # cx NaN: unset
                self.on_outside()
                return
            try:
                msg = deserialize_message(data, topic.msg_type)
            except Exception:  # noqa: BLE001 - whatever rmw says, the sample is malformed
                self.on_reject("malformed sample")
                return
            topic.callback(msg)
        return take

    def _retire_expired(self) -> None:
        now = self.clock()
        while self.retiring and self.retiring[0][0] <= now:
            _, subs = self.retiring.pop(0)
            for s in subs:
                self.node.destroy_subscription(s)
