"""What both physics backends (sim.physics.World, sim.flat_world.FlatWorld) do alike with their robots: the
scenario's spacing checked against the bodies and the start headings drawn (spawn), and the commands held:
which robots live, their last (v, omega) clipped to the body's limits, its sim-time stamp, and sim time.
Each backend keeps `_alive`, `_v_cmd`, `_w_cmd`, `_stamp`, `_steps` and `params` (WorldParams)."""
from __future__ import annotations

import math

import numpy as np

from collabots_ros.behaviour.layers.steering import clamp
from collabots_ros.sim import SimError


def check_spacing(scenario, params) -> None:
    """SimError when the scenario's robots could spawn overlapping bodies of params.robot_radius."""
    if scenario.robots.min_spacing < 2 * params.robot_radius:
        raise SimError(f"scenario {scenario.source}: robots.min_spacing: must be >= 2*robot_radius = "
                       f"{2 * params.robot_radius:g} so bodies do not spawn overlapping "
                       f"(got {scenario.robots.min_spacing:g})")


def start_yaws(scenario, count: int, yaws=None) -> np.ndarray:
    """The robots' start headings: `yaws` when given (one per robot), else drawn from the scenario's seed."""
    if yaws is None:
        return np.random.default_rng(scenario.seed + 1).uniform(-math.pi, math.pi, count)
    if len(yaws) != count:
        raise SimError(f"spawn_robots: yaws must have one entry per robot ({count}, got {len(yaws)})")
    return np.asarray(yaws, dtype=float)


class WorldCommands:
    _alive: np.ndarray
    _v_cmd: np.ndarray
    _w_cmd: np.ndarray
    _stamp: np.ndarray
    _steps: int

    def _init_commands(self, n: int) -> None:
        self._steps = 0
        self._alive = np.zeros(n, dtype=bool)
        self._v_cmd = np.zeros(n)
        self._w_cmd = np.zeros(n)
        self._stamp = np.full(n, -np.inf)

    def _live(self, robot_id: int) -> int:
        if not (0 <= int(robot_id) < len(self._alive)) or not self._alive[int(robot_id)]:
            raise SimError(f"robot_id {robot_id}: no such robot (alive: {self.robot_ids})")
        return int(robot_id)

    @property
    def robot_ids(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self._alive)]

    @property
    def sim_time(self) -> float:
        return self._steps * self.params.time_step

    def commanded_ids(self) -> list[int]:
        """Live robots whose last command is younger than cmd_timeout (the others are braking or stopped)."""
        fresh = self._alive & ((self.sim_time - self._stamp) <= self.params.cmd_timeout)
        return [int(i) for i in np.flatnonzero(fresh)]

    def set_command(self, robot_id: int, v: float, omega: float, stamp: float | None = None) -> None:
        """Commanded (v, omega), clipped to max_speed / max_omega; `stamp` = sim time it was sent [now]."""
        self._check(robot_id)
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise SimError(f"set_command: v and omega must be finite (got v={v!r}, omega={omega!r})")
        pr = self.params
        self._v_cmd[robot_id] = clamp(float(v), pr.max_speed)
        self._w_cmd[robot_id] = clamp(float(omega), pr.max_omega)
        self._stamp[robot_id] = self.sim_time if stamp is None else float(stamp)

    def _fresh_targets(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) each robot drives towards: its command, or (0, 0) once it is older than cmd_timeout."""
        fresh = (self.sim_time - self._stamp[ids]) <= self.params.cmd_timeout
        return np.where(fresh, self._v_cmd[ids], 0.0), np.where(fresh, self._w_cmd[ids], 0.0)
