"""A plug-in that fails on purpose (test_behaviour_plugin.py, test_runtime_plugins.py): from sim 2 s robot 3
raises and robot 5 returns a NaN speed; every other robot disperses."""
import math

from collabots_ros.behaviour.perception import Action
from collabots_ros.examples.dispersion import Dispersion


class Broken(Dispersion):
    def step(self, p):
        if p.t > 2.0 and self.robot.robot_id == 3:
            raise RuntimeError("boom")
        if p.t > 2.0 and self.robot.robot_id == 5:
            return Action(math.nan, 0.0, 1)
        return super().step(p)
