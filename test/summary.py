"""A robot node's summary line (nodes/robot.py RobotNode.summary, written when it stops), read back: its
rejections counted by reason."""
from __future__ import annotations

import re


def rejections(log: str, robot_id: int) -> dict[str, int]:
    """reason -> count from the last summary of robot `robot_id` in a process log (every reason it counted)."""
    lines = [ln for ln in log.splitlines() if f"robot {robot_id}: delivered " in ln]
    assert lines, f"no summary of robot {robot_id} in:\n{log[-2000:]}"
    m = re.search(r" rejected (\d+) \((.*?)\), chirps held back", lines[-1])
    assert m, lines[-1]
    total, text = int(m.group(1)), m.group(2)
    counts = {} if text == "none" else {
        reason: int(n) for reason, n in (item.rsplit(": ", 1) for item in re.split(r", (?=[^,]+: \d+(?:,|$))", text))}
    assert sum(counts.values()) == total, (total, counts, lines[-1])
    return counts


class Acked:
    """What reliable writers sent, credited once they report every sample acknowledged by all their matched
    readers (then each reader holds it, to take and count). At most `window` samples are in flight, fewer than
    the writers' history depth (50), so that none is overwritten before it is acknowledged."""

    def __init__(self, pubs, window: int = 40):
        self.pubs, self.window = pubs, window
        self.pending: list = []
        self.credited: list = []
        self.lost = 0  # samples not acknowledged in time: not credited

    def _acked(self, timeout: float) -> bool:
        from rclpy.duration import Duration
        return all(p.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9))) for p in self.pubs)

    def sent(self, item) -> None:
        """One sample published on one of the writers (item: what to credit for it)."""
        self.pending.append(item)
        if len(self.pending) >= self.window:
            self.settle(5.0)
        elif self._acked(0.0):
            self.credited += self.pending
            self.pending = []

    def settle(self, timeout: float = 10.0) -> None:
        if self.pending:
            if self._acked(timeout):
                self.credited += self.pending
            else:
                self.lost += len(self.pending)
            self.pending = []
