"""Aggregation: go to the centroid of the neighbours heard; with none, walk at random. Metric: the
fraction of robots in the largest cluster (metrics/patterns.py)."""
import math
from dataclasses import dataclass

from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Plugin, drive, heard, walls


class Aggregation(Plugin):
    metric = "largest_cluster"

    @dataclass
    class Params:
        speed: float = 0.15  # m/s
        gap: float = 0.22  # m, centre to centre: closer than this to the centroid, the robot stays
        turn_every: float = 4.0  # s, mean time between new headings of the random walk

    heading = math.nan

    def step(self, p: Perception) -> Action:
        prm, body, rng = self.robot.params, self.robot.body, self.robot.rng
        near = heard(p, body.neighbour_ttl)
        if near:
            cx = sum(n.x for n in near) / len(near) - p.x
            cy = sum(n.y for n in near) / len(near) - p.y
            d = math.hypot(cx, cy)
            if d < prm.gap:
                return Action(0.0, 0.0, layer=2)
            s = min(prm.speed, body.max_speed, d)
            return drive(s * cx / d, s * cy / d, p, body, layer=2)
        wx, wy = walls(p, 0.3)
        if math.isnan(self.heading) or rng.random() < 0.1 / prm.turn_every or math.hypot(wx, wy) > 0.3:
            self.heading = math.atan2(wy, wx) if math.hypot(wx, wy) > 0.3 else rng.uniform(-math.pi, math.pi)
        s = min(prm.speed, body.max_speed)
        return drive(s * math.cos(self.heading), s * math.sin(self.heading), p, body, layer=1)
