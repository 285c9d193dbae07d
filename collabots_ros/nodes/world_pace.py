"""The world's clocks, pure (no rclpy): pacing sim time to a real-time factor, and schedules that fire once
per period of sim time. Part of nodes/world.py's WorldNode (free-running and lockstep alike)."""
from __future__ import annotations

import math
import time


class Pace:
    """The world's wall clock: pacing to real_time_factor (settable at run time: it paces from that moment on)
    and the real-time factor achieved between two reports."""

    def __init__(self, target: float) -> None:
        self.wall0 = self.last_wall = self.anchor_wall = time.monotonic()
        self.target, self.last_sim, self.anchor_sim = target, 0.0, 0.0

    def achieved(self, t: float) -> tuple[float, float]:
        """(real-time factor since the last call, wall s since the start)."""
        now = time.monotonic()
        rtf = (t - self.last_sim) / max(now - self.last_wall, 1e-9)
        self.last_wall, self.last_sim = now, t
        return rtf, now - self.wall0

    def wait(self, t: float, target: float) -> None:
        """Sleep until sim time t is due at `target` sim s per wall s (0: not at all)."""
        if target != self.target:
            self.target, self.anchor_wall, self.anchor_sim = target, time.monotonic(), t
        if target > 0:
            lag = (self.anchor_wall + (t - self.anchor_sim) / target) - time.monotonic()
            if lag > 0:
                time.sleep(lag)


class Every:
    """Fires once per period of sim time (no drift: the next due time advances by whole periods)."""

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self.due = 0.0

    def __call__(self, t: float) -> bool:
        if t + 1e-9 < self.due:
            return False
        self.due += self.period * max(1, math.floor((t - self.due) / self.period) + 1)
        return True
