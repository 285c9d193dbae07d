"""Every callback of a node runs inside a guard: an exception ends neither rclpy's spin() nor the process.

rclpy lets an exception raised in any callback (subscription, timer, service, future) out of spin(), which
ends the process. A robot fed one well-formed but hostile neighbour message must not die of it: the guard
catches the exception, drops what the callback was handling, counts it by reason (on_error, e.g. the
node's rejection counters) and logs the first of each kind with its traceback; the node goes on.
KeyboardInterrupt and SystemExit are not caught (they are how a process is stopped).
"""
from __future__ import annotations

import traceback
from collections.abc import Callable
from functools import wraps
from typing import Any


class CallbackGuard:
    def __init__(self, log: Callable[[str], None], on_error: Callable[[str], None] | None = None,
                 running: Callable[[], bool] | None = None):
        """running: whether the node's context is still up (node.context.ok). A callback that raises once it
        is down raced the signal handler's shutdown (a publish on a context just invalidated): a stop, neither
        counted nor logged, as the process's own spin treats it (nodes/shutdown.quiet_stop)."""
        self.log, self.on_error, self.running = log, on_error, running
        self.errors: dict[str, int] = {}  # reason -> count

    @property
    def total(self) -> int:
        return sum(self.errors.values())

    def failed(self, what: str, exc: BaseException) -> None:
        reason = f"{what} raised {type(exc).__name__}"
        first = reason not in self.errors
        self.errors[reason] = self.errors.get(reason, 0) + 1
        if self.on_error is not None:
            self.on_error(reason)
        if first:  # the first of each kind with its traceback; the rest are counted
            self.log(f"{reason} (input dropped, the node goes on; later ones only counted): {exc}\n"
                     + "".join(traceback.format_exception(exc)).rstrip())

    def wrap(self, fn: Callable[..., Any], what: str | None = None, default: Any = None) -> Callable[..., Any]:
        """fn guarded: on an exception the call returns `default`."""
        name = what or getattr(fn, "__name__", "callback").lstrip("_")

        @wraps(fn)
        def guarded(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except Exception as e:  # noqa: BLE001 - any callback's failure, counted and logged
                if self.running is None or self.running():
                    self.failed(name, e)
                return default
        return guarded
