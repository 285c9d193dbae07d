"""The controller plug-in API (docs/behaviours.md): a user's controller, Perception in, Action out.

A plug-in is a class; the robot node (nodes/robot.py, parameter `controller`) and the loop without ROS
(sim/plugins.py) make one per robot with a Robot, its whole view of the platform, and call step() once per
control period:

    class Flocking(Plugin):
        @dataclass
        class Params:
            k_align: float = 1.0  # weight of the alignment rule
        def step(self, p: Perception) -> Action:
            ...

Found by `module:Class`, `path/to/file.py:Class` or a name: the built-ins below, then the entry points of
the group `collabots_ros.controllers` of every installed package. Pure: no rclpy, no DDS, no world.
"""
from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import numpy as np

from collabots_ros.trust.plausibility import MapBounds
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Advertised, ChirpOut, Perception
from collabots_ros.core.pheromone import Deposit, PheromoneParams, PheromoneTable
from collabots_ros.core.topomap import TopologicalMap

__all__ = ["GROUP", "BUILTIN", "DEFAULT", "Guarded", "Links", "Pheromone", "Plugin", "PluginError", "Robot",
           "bad_action", "drive", "heard", "load_plugin", "plugin_name", "prefix_of", "specs_of", "params_from", "walls"]

GROUP = "collabots_ros.controllers"  # the entry-point group an installed package registers plug-ins in
DEFAULT = "paper"
BUILTIN = {
    "paper": "collabots_ros.behaviour.paper:Paper",
    "dispersion": "collabots_ros.examples.dispersion:Dispersion",
    "aggregation": "collabots_ros.examples.aggregation:Aggregation",
    "flocking": "collabots_ros.examples.flocking:Flocking",
    "random_walk": "collabots_ros.examples.random_walk:RandomWalk",
    "majority": "collabots_ros.examples.majority:Majority",
}
TOLERANCE = 1.01  # an Action's |v| and |omega| may exceed the body's limits by 1 % (rounding), no more


class PluginError(ValueError):
    """A plug-in that cannot be found or loaded, or that failed at run time; the message is one line."""


class Pheromone:
    """The robot's own pheromone table on its topological map (core/pheromone.py; docs/swarm_core.md).

    Reading: place(x, y), tau(i, j), neighbours(i), position(i); the four controls (evaporation, aging,
    limiting, smoothing) are `controls` (robot parameters rho, agefactor, tau_max, delta and their
    switches). Writing: deposit(path) lays on the own table and is sent to the neighbours in range, who merge
    it once. Evaporation runs on the robot's clock (evaporation_period); deposits heard are merged before
    step()."""

    def __init__(self, table: PheromoneTable, topomap: TopologicalMap) -> None:
        self.table, self.topomap = table, topomap
        self.sent: list[tuple[list[int], Deposit]] = []  # to broadcast, taken by the node or the loop

    @property
    def controls(self) -> PheromoneParams:
        return self.table.params

    def place(self, x: float, y: float) -> int:
        return self.topomap.nearest_place(x, y)

    def position(self, place: int) -> tuple[float, float]:
        return self.topomap.position(place)

    def neighbours(self, place: int) -> list[int]:
        return self.topomap.neighbours(place)

    def tau(self, i: int, j: int) -> float:
        return self.table.tau(i, j)

    def deposit(self, path: list[int], hops: float = 0) -> Deposit:
        """Reinforce the edges of path (places, at least 2) with strength agefactor ** hops, and send it."""
        dep = self.table.deposit(path, hops=hops)
        self.sent.append((list(path), dep))
        return dep

    def take(self) -> list[tuple[list[int], Deposit]]:
        out, self.sent = self.sent, []
        return out


class Links:
    """Physical links for assembly: ask for a link to a robot in contact (the world refuses otherwise); the
    answer arrives in a later period (`linked`, and on_result if set)."""

    def __init__(self) -> None:
        self.linked: set[int] = set()
        self.on_result: Callable[[int, bool, bool], None] | None = None
        self._asked: list[tuple[int, bool, bool]] = []

    def attach(self, other: int, hinge: bool = False) -> None:
        """A rigid link (a beam over a gap), or hinged (free in pitch: a chain up a ramp)."""
        self.request(other, True, hinge)

    def detach(self, other: int) -> None:
        self.request(other, False)

    def request(self, other: int, attach: bool, hinge: bool = False) -> None:
        self._asked.append((int(other), bool(attach), bool(hinge)))

    def take(self) -> list[tuple[int, bool, bool]]:
        """(other, attach, hinge) asked this period (the node or the loop sends them to the world)."""
        out, self._asked = self._asked, []
        return out

    def result(self, other: int, attach: bool, ok: bool) -> None:
        if ok:
            (self.linked.add if attach else self.linked.discard)(int(other))
        if self.on_result is not None:
            self.on_result(int(other), bool(attach), bool(ok))


@dataclass
class Robot:
    """A plug-in's whole view of the platform, given at construction (its own robot only)."""

    robot_id: int
    params: Any  # the plug-in's Params instance (robot parameters <prefix><field>), or None
    body: BehaviourParams  # body and motion limits (max_speed, max_omega, robot_radius, ...): robot parameters
    rng: np.random.Generator  # seeded from (seed, robot_id): the plug-in's only randomness
    pheromone: Pheromone
    links: Links = field(default_factory=Links)
    arena: MapBounds = field(default_factory=lambda: MapBounds(0.0, 0.0, 8.0, 8.0))  # the map's extent
    config: Mapping[str, Any] = field(default_factory=dict)  # every robot parameter's value (read only)
    log: Callable[[str], None] = print  # one line to the robot's log
    rejected: list[str] = field(default_factory=list)  # reasons of inputs the plug-in refused (counted)

    def reject(self, reason: str) -> None:
        """Count an input the plug-in refuses (shown in the robot's summary with the node's own)."""
        self.rejected.append(str(reason))


class Plugin:
    """The base of a controller plug-in. Class attributes (all optional):

    Params     a dataclass with defaults: its fields become robot parameters <prefix><field>
    prefix     their prefix (None: the class name in lower case and "_")
    fixed      Params fields read at start-up only (read-only robot parameters); the rest may be set at run time
    metric     the swarm metric the measurement reports for this behaviour (metrics/patterns.py METRICS)
    """

    Params: type | None = None
    prefix: str | None = None
    fixed: frozenset[str] = frozenset()
    metric: str | None = None

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def step(self, p: Perception) -> Action:
        raise NotImplementedError

    def retune(self, body: BehaviourParams | None, params: Any | None) -> None:
        """New parameter values from the next period on (ros2 param set); default: replace them in place."""
        for old, new in ((self.robot.body, body), (self.robot.params, params)):
            if new is not None and old is not None:
                for f in dataclasses.fields(new):
                    setattr(old, f.name, getattr(new, f.name))

    def heard_deposit(self, deposit: Deposit, path: list[int], relay_hops: int) -> Deposit | None:
        """A neighbour's deposit, merged into the own table just now: a Deposit to relay, or None."""
        return None


# --- finding and checking plug-ins ----------------------------------------------------------------
def _resolve(spec: str) -> str:
    if ":" in spec:
        return spec
    if spec in BUILTIN:
        return BUILTIN[spec]
    for ep in entry_points(group=GROUP):
        if ep.name == spec:
            return ep.value
    names = sorted(set(BUILTIN) | {ep.name for ep in entry_points(group=GROUP)})
    raise PluginError(f"controller {spec!r}: no such plug-in (want module:Class, file.py:Class or one of "
                      f"{', '.join(names)})")


def load_plugin(spec: str) -> type:
    """The plug-in class named by spec; PluginError (one line) if it is not there or not a plug-in."""
    spec = str(spec).strip()
    if not spec:
        raise PluginError("controller: empty (want module:Class, file.py:Class or a name)")
    target = _resolve(spec)
    where, _, name = target.rpartition(":")
    if not where or not name:
        raise PluginError(f"controller {spec!r}: want module:Class or file.py:Class")
    try:
        if where.endswith(".py"):
            path = Path(where).expanduser().resolve()
            if not path.is_file():
                raise PluginError(f"controller {spec!r}: no file {path}")
            modname = f"collabots_plugin_{path.stem}_{abs(hash(str(path)))}"
            module = sys.modules.get(modname)
            if module is None:
                loader = importlib.util.spec_from_file_location(modname, path)
                module = importlib.util.module_from_spec(loader)
                sys.modules[modname] = module
                loader.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except PluginError:
        raise
    except ModuleNotFoundError as e:
        raise PluginError(f"controller {spec!r}: module {e.name!r} not found") from None
    except Exception as e:  # noqa: BLE001 - the user's module failed while importing
        raise PluginError(f"controller {spec!r}: importing {where} failed: {type(e).__name__}: {e}") from None
    cls = getattr(module, name, None)
    if cls is None:
        raise PluginError(f"controller {spec!r}: {where} has no {name}")
    if not (isinstance(cls, type) and callable(getattr(cls, "step", None))):
        raise PluginError(f"controller {spec!r}: {name} is not a plug-in class (it needs step(perception))")
    params = getattr(cls, "Params", None)
    if params is not None and not dataclasses.is_dataclass(params):
        raise PluginError(f"controller {spec!r}: {name}.Params must be a dataclass")
    return cls


def plugin_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def prefix_of(cls: type) -> str:
    p = getattr(cls, "prefix", None)
    return f"{cls.__name__.lower()}_" if p is None else str(p)


def specs_of(cls: type) -> list:
    """The plug-in's own robot parameters (node_params.ParamSpec), from its Params dataclass."""
    params = getattr(cls, "Params", None)
    if params is None:
        return []
    from collabots_ros.node_params import dataclass_specs, read_only
    prefix = prefix_of(cls)
    specs = dataclass_specs(params, note=f"controller {cls.__name__}", prefix=prefix)
    return read_only(specs, {prefix + n for n in getattr(cls, "fixed", ())})


def params_from(cls: type, values: Mapping[str, Any]):
    """The plug-in's Params from robot parameter values (its defaults where a value is missing)."""
    params = getattr(cls, "Params", None)
    if params is None:
        return None
    prefix = prefix_of(cls)
    given = {f.name: values[prefix + f.name] for f in dataclasses.fields(params) if prefix + f.name in values}
    try:
        return params(**given)
    except (TypeError, ValueError) as e:
        raise PluginError(f"controller {cls.__name__} parameters: {e}") from None


def bad_action(a: object, body: BehaviourParams) -> str | None:
    """Why an Action cannot drive the body (None: it can): not an Action, a non-finite or out-of-range
    speed or turn rate, a bad layer, chirps or state."""
    if not isinstance(a, Action):
        return f"returned {type(a).__name__}, not an Action"
    for name, value, limit in (("v", a.v, body.max_speed), ("omega", a.omega, body.max_omega)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"Action.{name} is {value!r}"
        if abs(value) > limit * TOLERANCE:
            return f"Action.{name} {value:g} is beyond the body's limit {limit:g}"
    if isinstance(a.layer, bool) or not isinstance(a.layer, (int, np.integer)) or not 0 <= int(a.layer) <= 255:
        return f"Action.layer is {a.layer!r} (an int 0..255)"
    if not isinstance(a.state, Advertised):
        return f"Action.state is {type(a.state).__name__}, not an Advertised"
    best = [math.isnan(float(v)) for v in (a.state.fitness, a.state.best_x, a.state.best_y)]
    if any(best) and not all(best):  # receivers refuse such a RobotState
        return "Action.state: fitness, best_x and best_y must be all NaN or all numbers"
    if not isinstance(a.chirps, list) or not all(isinstance(c, ChirpOut) for c in a.chirps):
        return "Action.chirps must be a list of ChirpOut"
    return None


class Guarded:
    """Runs a plug-in's step with the checks: a step that raises or returns a bad Action stops the robot
    (v = omega = 0 from then on, the plug-in is not called again) with one error line naming both."""

    def __init__(self, plugin: object, name: str, robot_id: int, body: BehaviourParams) -> None:
        self.plugin, self.name, self.robot_id, self.body = plugin, name, int(robot_id), body
        self.error: str | None = None

    def step(self, p: Perception) -> tuple[Action, str | None]:
        """(the Action to carry out, the error line if the plug-in failed just now)."""
        if self.error is not None:
            return Action(0.0, 0.0, 0), None
        try:
            a = self.plugin.step(p)
            why = bad_action(a, self.body)
        except Exception as e:  # noqa: BLE001 - the user's code: any failure stops this robot only
            why = f"raised {type(e).__name__}: {' '.join(str(e).split())[:200]}"
        if why is None:
            return a, None
        self.error = f"controller {self.name} failed on robot {self.robot_id} at sim {p.t:.1f} s: {why}; robot stopped"
        return Action(0.0, 0.0, 0), self.error


# --- helpers for plug-ins ---------------------------------------------------------------------------
def heard(p: Perception, ttl: float = 1.0) -> list:
    """The neighbours (behaviour.perception.Neighbour) heard within the last ttl s."""
    return [n for n in p.neighbours.values() if p.t - n.stamp <= ttl]


def drive(vx: float, vy: float, p: Perception, body: BehaviourParams, layer: int = 1,
          state: Advertised | None = None, reverse: bool = False) -> Action:
    """An Action following a world-frame velocity wish (m/s), with the paper's protection filter (layer 0:
    slow and turn away from rays and heard robots in the way) applied, within the body's limits."""
    from collabots_ros.behaviour.layers.avoid import protect
    from collabots_ros.behaviour.layers.shared import Memory
    from collabots_ros.behaviour.layers.steering import steer
    w = protect(steer(vx, vy, p.yaw, body, reverse=reverse), p, Memory(robot_id=-1, neighbours=heard(p, body.neighbour_ttl)), body)
    return Action(v=w.v, omega=w.omega, layer=layer, state=state if state is not None else Advertised())


def walls(p: Perception, reach: float) -> tuple[float, float]:
    """A world-frame push (sum of unit vectors, weighted 1 - r/reach) away from every ray hit nearer than reach."""
    fx = fy = 0.0
    for r, a in zip(p.ranges.tolist(), p.ray_angles.tolist()):
        if math.isfinite(r) and r < min(reach, p.range_max):
            w = 1.0 - r / reach
            fx -= w * math.cos(p.yaw + a)
            fy -= w * math.sin(p.yaw + a)
    return fx, fy
