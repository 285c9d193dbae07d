"""Subscriptions that the executor never waits on: their node takes from them itself, at its control tick.

rclpy's executor wakes for every sample that arrives on any subscription and then passes over every entity
of every node in the process (docs/scaling.md, "Where a robot process's time goes"). A robot node needs its
swarm messages and most of its sensors only at its control tick, so waking for each of them (about 130 a
second for a lone robot among 20) costs more than handling them. A subscription in a `Polled` callback group
is a normal subscription of the node (it is matched, shown by graph tools and destroyed with the node), but
the executor leaves it out of its wait set, as it does any entity whose callback group says it cannot
execute; its samples wait in the DDS reader's history until the node takes them.
"""
from __future__ import annotations

from collections.abc import Callable
from contextlib import ExitStack
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message


class Polled(CallbackGroup):
    """A callback group whose entities the executor never waits on nor runs."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        return None


def _never(_: Any) -> None:
    raise RuntimeError("a polled subscription's callback is never run by the executor")


def polled_subscription(node: Node, group: Polled, msg_type: Any, topic: str, qos: Any,
                        event_callbacks: Any = None, **kwargs: Any):
    """A raw subscription of `node` in `group`: take from it with take_raw()."""
    return node.create_subscription(msg_type, topic, _never, qos, callback_group=group, raw=True,
                                    event_callbacks=event_callbacks, **kwargs)


def take_raw(sub: Any, msg_type: Any) -> bytes | None:
    """The oldest sample queued on a raw subscription, as serialized bytes; None when none is."""
    with sub.handle:
        got = sub.handle.take_message(msg_type, True)
    return None if got is None else got[0]


def take_each(sub: Any, msg_type: Any, callback: Callable[[Any], None], on_malformed: Callable[[], None]) -> int:
    """Every sample queued on a raw subscription, deserialised and handed to callback in arrival order; one
    that does not deserialise is counted by on_malformed() and skipped. How many were taken."""
    taken = 0
    while (data := take_raw(sub, msg_type)) is not None:
        taken += 1
        try:
            msg = deserialize_message(data, msg_type)
        except Exception:  # noqa: BLE001 - whatever rmw says, the sample is malformed
            on_malformed()
            continue
        callback(msg)
    return taken


class Latest:
    """A sensor read at the tick: every queued sample is taken, the newest deserialised and handed on."""

    def __init__(self, sub: Any, msg_type: Any, callback: Callable[[Any], None],
                 on_reject: Callable[[str], None], limit: int = 64):
        self.sub, self.msg_type, self.callback, self.on_reject, self.limit = sub, msg_type, callback, on_reject, limit

    def poll(self) -> bool:
        """True when a new reading was handed on."""
        last = None
        for _ in range(self.limit):
            data = take_raw(self.sub, self.msg_type)
            if data is None:
                break
            last = data
        if last is None:
            return False
        try:
            msg = deserialize_message(last, self.msg_type)
        except Exception:  # noqa: BLE001 - whatever rmw says, the sample is malformed
            self.on_reject("malformed sensor sample")
            return False
        self.callback(msg)
        return True


class SampleWait:
    """A wait set of polled subscriptions alone: a thread that takes from them itself sleeps until one of them
    holds a sample (or a timeout), without the executor's pass over every entity of every node, which at 200
    robots cost the world's spinner 0.35 ms of CPU for each StepCommand it woke for (docs/scaling.md)."""

    def __init__(self, node: Node, subs: list) -> None:
        self.context, self.subs = node.context, list(subs)
        with self.context.handle:
            self.ws = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, self.context.handle)

    def wait(self, timeout: float) -> None:
        """Return once a subscription holds a sample, or after `timeout` wall s."""
        with ExitStack() as stack:
            stack.enter_context(self.context.handle)
            self.ws.clear_entities()
            for sub in self.subs:
                stack.enter_context(sub.handle)
                self.ws.add_subscription(sub.handle)
            self.ws.wait(max(0, int(timeout * 1e9)))

    def destroy(self) -> None:
        self.ws.destroy_when_not_in_use()
