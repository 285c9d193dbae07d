"""What a robot node reports of itself: RobotStatus on <ns>/status (its counters) and the one-line summary it
prints when it stops (delivered, out of range, rejected by reason, callback errors, what it heard, its pheromone).
Part of nodes/robot.py's RobotNode."""
from __future__ import annotations

from collabots_ros.nodes import convert


class RobotReport:
    """The reporting side of RobotNode."""

    def _log_error(self, text: str) -> None:
        if self.context.ok():  # a publish racing the shutdown is a stop, not an error
            self.get_logger().error(text)

    def _publish_status(self) -> None:
        self.status_pub.publish(convert.robot_status(self.robot_id, self.hood, self.box.updates, self._now(),
                                                     self._stamp()))

    def summary(self) -> str:
        h = self.hood
        reasons = ", ".join(f"{k}: {v}" for k, v in sorted(h.reject_reasons.items())) or "none"
        return (f"robot {self.robot_id}: delivered {h.delivered}, out of range {h.out_of_range}, "
                f"callback errors {self.guard.total}, "
                f"rejected {h.rejected} ({reasons}), "
                + (f"chirps held back unbacked {self.controller.relay.unbacked}, " if self.controller else "")
                + (f"controller failed ({self.guarded.error}), " if self.guarded.error else "")
                + f"filter updates {self.box.updates}, timers made anew {max(self.timers_made - 1, 0)}, "
                + (f"lockstep periods short of inputs {self.driver.gaps}, " if self.lockstep else "")
                + f"heard {sorted(h.heard)}; pheromone: {len(self.pheromone.as_dict())} edges, merged "
                f"{self.pheromone.merged}, duplicates {self.pheromone.duplicates}, rejected {self.pheromone.rejected}")
