"""Random walk: straight runs of exponential length, a uniform turn between them, a new run away from a
wall or a robot in the way. Metric: the fraction of the arena's cells (0.5 m) visited (metrics/patterns.py)."""
import math
from dataclasses import dataclass

from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Plugin, drive, walls


class RandomWalk(Plugin):
    metric = "coverage"

    @dataclass
    class Params:
        speed: float = 0.15  # m/s
        mean_run: float = 5.0  # s, mean length of a straight run
        reach: float = 0.3  # m from the robot centre: a ray hit nearer starts a run away from it

    heading = math.nan
    run_until = 0.0

    def step(self, p: Perception) -> Action:
        prm, body, rng = self.robot.params, self.robot.body, self.robot.rng
        wx, wy = walls(p, prm.reach)
        blocked = math.hypot(wx, wy) > 0.2 and math.cos(math.atan2(wy, wx) - self.heading) < 0.0
        if math.isnan(self.heading) or p.t >= self.run_until or blocked:
            base = math.atan2(wy, wx) if blocked else self.heading if math.isfinite(self.heading) else p.yaw
            spread = 0.5 * math.pi if blocked else math.pi
            self.heading = base + rng.uniform(-spread, spread)
            self.run_until = p.t + rng.exponential(prm.mean_run)
        s = min(prm.speed, body.max_speed)
        return drive(s * math.cos(self.heading), s * math.sin(self.heading), p, body, layer=1)
