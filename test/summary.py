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
