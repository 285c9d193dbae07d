"""content_filter true: each node has its own DDS content-filtered subscriptions (MovingFilter), lossy with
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

import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.subscription_content_filter_options import ContentFilterOptions

from collabots_ros.nodes.polled import Polled, polled_subscription
from collabots_ros.nodes.screen import POLL_DEPTH_FACTOR, Member, Topic, ignore, deeper, drain, screen
from collabots_ros.trust.neighbourhood import FILTER_EXPRESSION, FilterBox


class MovingFilter:
    """One node's own subscriptions on `topics`, DDS content-filtered on `box` and following it."""

    def __init__(self, node: Node, topics: list[Topic], box: FilterBox, grace: float = 1.0,
                 clock: Callable[[], float] = time.monotonic,
                 on_reject: Callable[[str], None] = ignore, on_outside: Callable[[], None] = ignore,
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
