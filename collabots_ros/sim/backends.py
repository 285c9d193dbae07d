"""The world node's physics backends, by name (its `physics` parameter, swarm's --physics), and the check of
a scenario against one. Pure of pybullet: the launcher refuses a scenario a backend cannot simulate before
it starts any process; make_world imports the backend itself.

- pybullet (the default): rigid bodies on the scenario's floor (sim.physics.World), everything a scenario
  can hold, self-assembly included.
- kinematic: level discs driven by the same speed and acceleration limits, with exact contacts between
  discs, walls and obstacles, in numpy (sim.flat_world.FlatWorld); for very large swarms on flat or rough
  floors without gaps, slopes or links (docs/simulation.md, "The kinematic backend").
"""
from __future__ import annotations

from collabots_ros.sim import SimError
from collabots_ros.sim.scenario import Scenario
from collabots_ros.sim.world_params import WorldParams

BACKENDS = ("pybullet", "kinematic")


def refusal(backend: str, scenario: Scenario) -> str | None:
    """Why `backend` cannot run `scenario` (one line), or None."""
    if backend not in BACKENDS:
        return f"physics: unknown backend {backend!r} (one of {', '.join(BACKENDS)})"
    if backend == "kinematic" and scenario.terrain.difficult_zones:
        kinds = sorted({z.kind for z in scenario.terrain.difficult_zones})
        return (f"physics kinematic: scenario {scenario.name} has difficult zones ({', '.join(kinds)}); "
                f"crossing them needs rigid bodies: use physics pybullet")
    return None


def make_world(backend: str, scenario: Scenario, params: WorldParams, gui: bool = False):
    """The world of `backend` for `scenario` (SimError when it cannot hold it)."""
    if reason := refusal(backend, scenario):
        raise SimError(reason)
    if backend == "kinematic":
        if gui:
            raise SimError("physics kinematic: has no GUI (gui is pybullet's)")
        from collabots_ros.sim.flat_world import FlatWorld
        return FlatWorld(scenario, params)
    from collabots_ros.sim.physics import World
    return World(scenario, params, gui=gui)
