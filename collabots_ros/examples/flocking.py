"""Reynolds flocking: separation, alignment (the neighbours' velocities), cohesion, at a cruise speed,
turning away from walls. Metric: the polarisation order parameter |sum of unit headings| / N
(metrics/patterns.py)."""
import math
from dataclasses import dataclass

from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import Plugin, drive, heard, walls


class Flocking(Plugin):
    metric = "polarisation"

    @dataclass
    class Params:
        speed: float = 0.15  # m/s, cruise
        separation: float = 0.4  # m; nearer neighbours push the robot away
        k_separation: float = 1.5  # weight of the separation rule
        k_alignment: float = 1.0  # weight of the alignment rule
        k_cohesion: float = 0.4  # weight of the cohesion rule
        k_wall: float = 3.0  # weight of the push away from walls
        wall_reach: float = 0.45  # m from the robot centre

    def step(self, p: Perception) -> Action:
        prm, body = self.robot.params, self.robot.body
        hx, hy = math.cos(p.yaw), math.sin(p.yaw)  # keep going: the own heading
        near = heard(p, body.neighbour_ttl)
        ax = ay = cx = cy = sx = sy = 0.0
        for n in near:
            v = math.hypot(n.vx, n.vy)
            if v > 0.02:
                ax, ay = ax + n.vx / v, ay + n.vy / v
            dx, dy = n.x - p.x, n.y - p.y
            cx, cy = cx + dx, cy + dy
            d = math.hypot(dx, dy)
            if 1e-6 < d < prm.separation:
                sx, sy = sx - (1.0 - d / prm.separation) * dx / d, sy - (1.0 - d / prm.separation) * dy / d
        if near:
            a = math.hypot(ax, ay)
            if a > 1e-9:
                hx, hy = hx + prm.k_alignment * ax / a, hy + prm.k_alignment * ay / a
            hx, hy = hx + prm.k_cohesion * cx / len(near), hy + prm.k_cohesion * cy / len(near)
            hx, hy = hx + prm.k_separation * sx, hy + prm.k_separation * sy
        wx, wy = walls(p, prm.wall_reach)
        hx, hy = hx + prm.k_wall * wx, hy + prm.k_wall * wy
        h = math.hypot(hx, hy) or 1.0
        s = min(prm.speed, body.max_speed)
        return drive(s * hx / h, s * hy / h, p, body, layer=1)
