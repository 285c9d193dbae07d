"""WorldParams: the pybullet world's body, motor, sensor and solver constants (sim.physics.World), validated.
The kinematic world's constants are sim.kinematic.KinematicParams."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.sim import SimError

__all__ = ["WorldParams"]


@dataclass(frozen=True)
class WorldParams:
    time_step: float = 1.0 / 120.0  # measured stable; 2x cheaper than 1/240 (docs/simulation.md)
    robot_radius: float = BehaviourParams.robot_radius  # m; the one default of body and controller
    robot_height: float = 0.06
    robot_mass: float = 0.5
    max_speed: float = 0.25
    max_omega: float = 2.0
    max_accel: float = 0.5
    max_alpha: float = 4.0
    odom_noise: float = 0.01
    light_noise: float = 0.01
    proximity_rays: int = 8
    proximity_range: float = 0.5
    proximity_noise: float = 0.005
    cmd_timeout: float = 0.5
    attach_tolerance: float = 0.03
    traction_mu: float = 0.8  # rubber wheel on the floor
    max_drive_force: float = 1.5  # N, both motors: climbs asin(1.5 / (0.5 * 9.81)) = 17.8 deg at most
    motor_tau: float = 0.05  # s, time constant of the wheel speed loop
    link_max_force: float = 200.0  # N, strength of a self-assembly link
    # with the 5 mm bevel, 3/4/5-robot chains driven over gap.yaml crossed 2/5/6 of 9 runs at 20, 7/9/9 at 40;
    # at 40 a 5-chain's lead still jammed on the far lip in 5 of 20 gap_narrow harness seeds, at 80 in none
    solver_iterations: int = 80  # while links exist: with fewer a chain's lead sags and jams on a gap's far lip
    solver_iterations_unlinked: int = 10  # contacts alone are fine with 10, and it is cheaper with many robots
    cliff_ahead: float = 0.12  # m from the centre along the heading: 4 cm before the hull, room to brake
    cliff_range: float = 0.05  # m below the bottom face the cliff sensor reaches (reads this when no floor)
    # 2 halves the state reads and contact passes per sim second, but changes trajectories (docs/simulation.md)
    drive_every: int = 1  # physics steps per drive-law update, its forces held between (2: a 60 Hz motor loop)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SimError(f"WorldParams.{f.name}: must be a finite number (got {v!r})")
        positive = ("time_step", "robot_radius", "robot_height", "robot_mass", "max_speed", "max_omega",
                    "max_accel", "max_alpha", "proximity_range", "cmd_timeout", "traction_mu",
                    "max_drive_force", "motor_tau", "link_max_force", "cliff_ahead", "cliff_range")
        for name in positive:
            if getattr(self, name) <= 0:
                raise SimError(f"WorldParams.{name}: must be > 0 (got {getattr(self, name)!r})")
        for name in ("odom_noise", "light_noise", "proximity_noise", "attach_tolerance"):
            if getattr(self, name) < 0:
                raise SimError(f"WorldParams.{name}: must be >= 0 (got {getattr(self, name)!r})")
        if self.time_step > 0.02:
            raise SimError(f"WorldParams.time_step: must be <= 0.02 s for stable contacts (got {self.time_step})")
        if int(self.proximity_rays) != self.proximity_rays or self.proximity_rays < 1:
            raise SimError(f"WorldParams.proximity_rays: must be an integer >= 1 (got {self.proximity_rays!r})")
        for name in ("solver_iterations", "solver_iterations_unlinked", "drive_every"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise SimError(f"WorldParams.{name}: must be an integer >= 1 (got {v!r})")
