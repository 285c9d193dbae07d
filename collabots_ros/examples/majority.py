"""A collective decision between two target areas (best-of-2), by the majority rule with quality-weighted
dissemination (Valentini et al.): a robot goes to the area it favours, reads its quality there (the light
on the disc), then tells the others in the nest (the midpoint) for a time proportional to that quality,
and adopts the majority opinion of the robots it hears doing the same. The better area is advertised
longer, so it wins. Metric: time to consensus and whether it is the better area (metrics/patterns.py)."""
import math
from dataclasses import dataclass

from collabots_ros.behaviour.perception import Action, Advertised, Perception
from collabots_ros.behaviour.plugin import Plugin, drive, heard, walls

EXPLORE, DISSEMINATE = 2, 3  # shown as the layer


class Majority(Plugin):
    metric = "decision"
    fixed = frozenset({"a_x", "a_y", "b_x", "b_y"})

    @dataclass
    class Params:
        a_x: float = 1.0  # m, target area A (config/scenarios/two_targets.yaml)
        a_y: float = 2.0
        b_x: float = 3.0  # m, target area B
        b_y: float = 2.0
        dissemination: float = 12.0  # s of telling per unit of quality (mean; exponential)
        speed: float = 0.18  # m/s
        patience: float = 6.0  # s within 0.8 m of the area without reaching its disc: read the light there

    def __init__(self, robot):
        super().__init__(robot)
        self.opinion = robot.robot_id % 2  # 0: A, 1: B; an even split to start from
        self.state, self.until, self.quality, self.near = EXPLORE, 0.0, math.nan, 0.0

    def step(self, p: Perception) -> Action:
        prm, body, rng = self.robot.params, self.robot.body, self.robot.rng
        site = ((prm.a_x, prm.a_y), (prm.b_x, prm.b_y))
        here = math.dist((p.x, p.y), site[self.opinion])
        self.near = self.near if here < 0.8 else p.t  # since when it has been close (a crowd may keep it off the disc)
        if self.state == EXPLORE and (p.on_target and here < 0.6 or p.t - self.near > prm.patience):
            self.quality = p.light  # the area's quality: its light, read there
            self.state, self.until = DISSEMINATE, p.t + rng.exponential(prm.dissemination * self.quality)
        elif self.state == DISSEMINATE and p.t >= self.until:
            votes = [0, 0]
            votes[self.opinion] += 1
            for n in heard(p, body.neighbour_ttl):
                if n.layer == DISSEMINATE and math.isfinite(n.target_x):
                    votes[int(math.dist((n.target_x, n.target_y), site[1]) < math.dist((n.target_x, n.target_y), site[0]))] += 1
            if votes[0] != votes[1]:
                self.opinion = int(votes[1] > votes[0])
            self.state = EXPLORE
        goal = site[self.opinion] if self.state == EXPLORE else tuple((a + b) / 2 for a, b in zip(*site))
        gx, gy = goal[0] - p.x, goal[1] - p.y
        d = math.hypot(gx, gy) or 1.0
        wx, wy = walls(p, 0.3)
        s = min(prm.speed, body.max_speed, d)
        x, y = site[self.opinion]  # the opinion; the quality as a 'best' sampled there (all three or none)
        tell = Advertised(target_x=x, target_y=y, **({} if math.isnan(self.quality) else
                                                       dict(fitness=self.quality, best_x=x, best_y=y)))
        return drive(s * gx / d + s * wx, s * gy / d + s * wy, p, body, layer=self.state, state=tell)
