"""Dispersion: move away from every neighbour nearer than `distance`, and from walls; stand still when
none is. Metric: the mean nearest-neighbour distance (metrics/patterns.py)."""
import math
from dataclasses import dataclass

from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Plugin, drive, heard, walls


class Dispersion(Plugin):
    metric = "nearest_neighbour"

    @dataclass
    class Params:
        distance: float = 1.2  # m; a neighbour nearer than this pushes the robot away
        speed: float = 0.15  # m/s
        wall_reach: float = 0.35  # m from the robot centre; nearer ray hits push it away

    def step(self, p: Perception) -> Action:
        prm, body = self.robot.params, self.robot.body
        fx, fy = walls(p, prm.wall_reach)
        for n in heard(p, body.neighbour_ttl):
            dx, dy = p.x - n.x, p.y - n.y
            d = math.hypot(dx, dy)
            if 1e-6 < d < prm.distance:
                fx, fy = fx + (1.0 - d / prm.distance) * dx / d, fy + (1.0 - d / prm.distance) * dy / d
        f = math.hypot(fx, fy)
        if f < 0.05:  # nobody near: stay
            return Action(0.0, 0.0, layer=0)
        s = min(prm.speed, body.max_speed) * min(1.0, f)
        return drive(s * fx / f, s * fy / f, p, body, layer=1, reverse=True)
