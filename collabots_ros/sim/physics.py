"""The pybullet world: robot bodies, their sensors, the drive and self-assembly links, on a scenario's
static world (sim.terrain: floor, walls, obstacles, difficult zones).

The World is physics and sensors only; it takes no decision for a robot. A thin ROS node calls
`set_command` when a cmd_vel arrives and `step` every tick, and reads the sensors for each robot.
The drive law (why not wheels: a traction force capped by the motor and by mu N) is sim.drive, pure
numpy; this class reads the bodies' states for it and applies its forces. Sensor formulas: sim.sensors.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Self

import numpy as np
import pybullet as p

from collabots_ros.behaviour.layers.steering import clamp
from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.sim import SimError, sensors, terrain
from collabots_ros.sim.drive import GRAVITY, DriveLimits, drive
from collabots_ros.sim.scenario import Scenario

__all__ = ["GRAVITY", "World", "WorldParams"]

_RAY_BATCH = 8192  # stay below pybullet's per-call ray limit
# m, the bevel of the body's bottom edge: 2 cm in, 5 mm up (14 deg). A 45 deg 1 x 1 cm chamfer stopped
# 7 of 80 straight runs on 3 mm roughness: a terrain vertex against a 45 deg face needs m g tan 45 = 4.9 N
# of push, over max_drive_force; at 14 deg it is 1.2 N (docs/simulation.md)
_BEVEL_IN, _BEVEL_UP = 0.02, 0.005
_BAR_MASS = 0.05  # kg, a hinged pair's drawbar (a tenth of a robot: the solver copes with the mass ratio)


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


@dataclass(frozen=True)
class _States:
    """Every body's state after physics step `step`, rows by robot id (NaN for removed robots)."""

    step: int
    pos: np.ndarray  # (n, 3) m
    quat: np.ndarray  # (n, 4) xyzw
    rot: np.ndarray  # (n, 3, 3) body -> world
    lin: np.ndarray  # (n, 3) m/s, world frame
    ang: np.ndarray  # (n, 3) rad/s, world frame


def _quat_to_matrices(q: np.ndarray) -> np.ndarray:
    """(k,4) xyzw quaternions -> (k,3,3) rotation matrices (body -> world)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r = np.empty((len(q), 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - z * w)
    r[:, 0, 2] = 2 * (x * z + y * w)
    r[:, 1, 0] = 2 * (x * y + z * w)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - x * w)
    r[:, 2, 0] = 2 * (x * z - y * w)
    r[:, 2, 1] = 2 * (y * z + x * w)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


class World:
    """One pybullet physics client holding one scenario's world and its robots."""

    def __init__(self, scenario: Scenario, params: WorldParams | None = None, gui: bool = False) -> None:
        self.scenario = scenario
        self.params = params if params is not None else WorldParams()
        pr = self.params
        if scenario.robots.min_spacing < 2 * pr.robot_radius:
            raise SimError(f"scenario {scenario.source}: robots.min_spacing: must be >= 2*robot_radius = "
                             f"{2 * pr.robot_radius:g} so bodies do not spawn overlapping "
                             f"(got {scenario.robots.min_spacing:g})")
        self._cid = p.connect(p.GUI if gui else p.DIRECT)
        self._closed = False
        c = self._cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=pr.time_step, numSolverIterations=int(pr.solver_iterations_unlinked),
                                    numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=c)
        if gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=c)
        self.ray_angles: np.ndarray = sensors.ray_angles(int(pr.proximity_rays))
        built = terrain.build(scenario, c)
        self._static, self._wall_top = set(built.static), built.wall_top
        self.gates = built.gates  # the scenario's closings, raised at their time by the world node
        self._steps = 0
        n = scenario.robots.count
        self._bodies = np.full(n, -1, dtype=int)
        self._alive = np.zeros(n, dtype=bool)
        self._body_to_rid: dict[int, int] = {}
        self._v_cmd = np.zeros(n)
        self._w_cmd = np.zeros(n)
        self._stamp = np.full(n, -np.inf)
        self._v_ref = np.zeros(n)
        self._w_ref = np.zeros(n)
        self._reaction = np.zeros((n, 3))  # static-contact reaction force per robot, last step
        self._integ = np.zeros((n, 3))  # PI integrators: forward speed, sideways slip, yaw rate
        # the law's own step is the drive period: it integrates and rate-limits over drive_every physics steps
        self._limits = DriveLimits(**{f.name: getattr(pr, f.name) for f in fields(DriveLimits)
                                      if f.name not in ("time_step", "inertia_z", "inertia_xy")},
                                   time_step=pr.time_step * int(pr.drive_every), inertia_z=0.0, inertia_xy=0.0)
        self._cache: _States | None = None
        self._held: list[tuple[int, list[float], list[float], list[float]]] = []  # (body, force, at, torque)
        self._links: dict[tuple[int, int], tuple[int, ...]] = {}  # pair -> its constraint ids
        self._bars: dict[tuple[int, int], int] = {}  # hinged pair -> the body of its drawbar
        self._spawned = False
        self._index_bodies()

    # -- robots ----------------------------------------------------------------------------------
    def ground_height(self, x: float, y: float) -> float:
        """Height of the first static surface under (x, y) (terrain, ramp, plateau, obstacle)."""
        hits = p.rayTest([x, y, 50.0], [x, y, -50.0], physicsClientId=self._cid)
        return float(hits[0][3][2]) if hits and hits[0][0] >= 0 else 0.0

    def spawn_robots(self, yaws: list[float] | np.ndarray | None = None) -> list[int]:
        """Create the scenario's robots at their start positions; ids are 0..count-1.

        Headings are `yaws` when given (one per robot), else drawn from the scenario seed.
        """
        if self._spawned:
            raise SimError("spawn_robots: robots already spawned")
        pr, c = self.params, self._cid
        pts = self.scenario.start_positions()
        if yaws is None:
            yaws = np.random.default_rng(self.scenario.seed + 1).uniform(-math.pi, math.pi, len(pts))
        elif len(yaws) != len(pts):
            raise SimError(f"spawn_robots: yaws must have one entry per robot ({len(pts)}, got {len(yaws)})")
        shape = self._robot_shape()
        body = -1
        for rid, ((x, y), yaw) in enumerate(zip(pts, yaws)):
            z = self.ground_height(float(x), float(y)) + pr.robot_height / 2 + 0.002
            body = p.createMultiBody(pr.robot_mass, shape, basePosition=[x, y, z],
                                     baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=c)
            # the body itself slides freely; all horizontal ground force comes from the traction model
            p.changeDynamics(body, -1, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0, restitution=0.0,
                             activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
            if p.getConnectionInfo(c).get("connectionMethod") == p.GUI:
                p.changeVisualShape(body, -1, rgbaColor=[0.2, 0.4, 0.9, 1], physicsClientId=c)
            self._bodies[rid] = body
            self._alive[rid] = True
            self._body_to_rid[body] = rid
        self._spawned = True
        self._cache = None
        self._index_bodies()
        if body >= 0:
            inertia = p.getDynamicsInfo(body, -1, physicsClientId=c)[2]
            self._limits = replace(self._limits, inertia_xy=float(inertia[0]), inertia_z=float(inertia[2]))
        return list(range(len(pts)))

    def _robot_shape(self) -> int:
        """A convex disc body whose bottom edge is bevelled (`_BEVEL_IN` in, `_BEVEL_UP` up).

        The flat bottom is the support area (a chain of them bridges a gap); the chamfer lets the
        body ride over heightfield ridges and a lip a few mm high, where a sharp cylinder edge catches.
        The body origin is the centre of its height.
        """
        pr = self.params
        k = 8  # an octagon: as cheap as a cylinder primitive against the heightfield, 16 sides cost 2x
        ang = 2 * np.pi * np.arange(k) / k
        h2 = pr.robot_height / 2
        rings = [(pr.robot_radius, h2), (pr.robot_radius, -h2 + _BEVEL_UP), (pr.robot_radius - _BEVEL_IN, -h2)]
        verts = [[r * math.cos(a), r * math.sin(a), z] for r, z in rings for a in ang]
        return p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=self._cid)

    def _index_bodies(self) -> None:
        """Body id -> robot id (-1 if none) and body id -> is static, as arrays for the contact pass."""
        top = max([*self._static, *self._body_to_rid, 0]) + 1
        self._rid_of_body = np.full(top, -1, dtype=int)
        for body, rid in self._body_to_rid.items():
            self._rid_of_body[body] = rid
        self._is_static = np.zeros(top, dtype=bool)
        self._is_static[list(self._static)] = True

    def _check(self, robot_id: int) -> int:
        if not (0 <= int(robot_id) < len(self._alive)) or not self._alive[int(robot_id)]:
            raise SimError(f"robot_id {robot_id}: no such robot (alive: {self.robot_ids})")
        return int(self._bodies[int(robot_id)])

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

    def remove_robot(self, robot_id: int) -> None:
        """The robot disappears (its node is gone for good); its links go with it."""
        body = self._check(robot_id)
        for pair in [pr for pr in self._links if robot_id in pr]:
            self.detach(*pair)
        p.removeBody(body, physicsClientId=self._cid)
        self._held = [h for h in self._held if h[0] != body]
        self._cache = None
        self._alive[robot_id] = False
        del self._body_to_rid[body]
        self._index_bodies()

    def set_command(self, robot_id: int, v: float, omega: float, stamp: float | None = None) -> None:
        """Commanded (v, omega), clipped to max_speed / max_omega; `stamp` = sim time it was sent [now]."""
        self._check(robot_id)
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise SimError(f"set_command: v and omega must be finite (got v={v!r}, omega={omega!r})")
        pr = self.params
        self._v_cmd[robot_id] = clamp(float(v), pr.max_speed)
        self._w_cmd[robot_id] = clamp(float(omega), pr.max_omega)
        self._stamp[robot_id] = self.sim_time if stamp is None else float(stamp)

    # -- stepping --------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n physics steps of time_step; the drive law runs every drive_every of them."""
        if n < 0:
            raise SimError(f"step: n must be >= 0 (got {n})")
        every, c = int(self.params.drive_every), self._cid
        for _ in range(int(n)):
            if self._steps % every == 0:
                self._update_normals()  # the contacts of the step just taken
                self._drive()
            # pybullet clears external forces after every step: the held ones go on again each time
            for body, force, at, torque in self._held:
                p.applyExternalForce(body, -1, force, at, p.WORLD_FRAME, physicsClientId=c)
                p.applyExternalTorque(body, -1, torque, p.WORLD_FRAME, physicsClientId=c)
            p.stepSimulation(physicsClientId=c)
            self._steps += 1

    def _update_normals(self) -> None:
        """Sum, per robot, the reaction force vector (towards the robot) of its contacts with static bodies."""
        react = np.zeros((len(self._alive), 3))
        cps = p.getContactPoints(physicsClientId=self._cid)
        if cps:
            # one row per contact: body A, body B, normal on B (3), normal force
            rows = np.array([(cp[1], cp[2], *cp[7], cp[9]) for cp in cps])
            a, b = rows[:, 0].astype(int), rows[:, 1].astype(int)
            f = rows[:, 2:5] * rows[:, 5:6]
            rid, static = self._rid_of_body, self._is_static
            # a body removed since the last step may still be named by a stale contact
            known = (a < len(rid)) & (b < len(rid))
            a, b, f = a[known], b[known], f[known]
            ra, rb = rid[a], rid[b]
            m = (ra >= 0) & static[b]  # normalOnB points from B (ground) towards A (robot)
            np.add.at(react, ra[m], f[m])
            m = (rb >= 0) & static[a]
            np.add.at(react, rb[m], -f[m])
        self._reaction = react

    def _states(self) -> _States:
        """Every live body's pose and velocity after the last step: read from pybullet once per step.

        The drive law and every sensor read between two steps share this one read (two pybullet calls
        per robot), instead of each reading the body again.
        """
        if self._cache is not None and self._cache.step == self._steps:
            return self._cache
        c, n = self._cid, len(self._alive)
        pos, quat = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
        lin, ang = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
        ids = np.flatnonzero(self._alive)
        get_pose, get_vel = p.getBasePositionAndOrientation, p.getBaseVelocity
        for rid, body in zip(ids.tolist(), self._bodies[ids].tolist()):
            pos[rid], quat[rid] = get_pose(body, physicsClientId=c)
            lin[rid], ang[rid] = get_vel(body, physicsClientId=c)
        rot = np.full((n, 3, 3), np.nan)
        rot[ids] = _quat_to_matrices(quat[ids])
        self._cache = _States(self._steps, pos, quat, rot, lin, ang)
        return self._cache

    def _drive(self) -> None:
        """The drive law for every live robot; its forces are held until the next drive step."""
        ids = np.flatnonzero(self._alive)
        self._held = []
        if len(ids) == 0:
            return
        pr = self.params
        st = self._states()
        # a robot whose commands stop coming stops: target (0, 0) after cmd_timeout
        fresh = (self.sim_time - self._stamp[ids]) <= pr.cmd_timeout
        rot = st.rot[ids]
        out = drive(self._limits, np.where(fresh, self._v_cmd[ids], 0.0), np.where(fresh, self._w_cmd[ids], 0.0),
                    self._v_ref[ids], self._w_ref[ids], self._integ[ids], rot, st.lin[ids], st.ang[ids],
                    self._reaction[ids])
        self._v_ref[ids], self._w_ref[ids], self._integ[ids] = out.v_ref, out.w_ref, out.integ
        # held in the world frame at the centre of mass of this step: over a second held step the body moves
        # about 2 mm, nearly along the force, so the torque that adds is negligible
        g = out.grip > 0.0
        self._held = list(zip(self._bodies[ids][g].tolist(), out.force[g].tolist(), st.pos[ids][g].tolist(),
                              out.torque[g].tolist()))

    # -- ground truth (for the measurement component only) ---------------------------------------
    def ground_truth(self, robot_id: int) -> tuple[float, float, float, float, float, float]:
        """(x, y, yaw, vx, vy, omega) in the world frame; never for a robot's controller."""
        self._check(robot_id)
        st, rid = self._states(), int(robot_id)
        # pybullet's own matrix, as before the state cache: the single-robot readings stay bit for bit the same
        rot = p.getMatrixFromQuaternion(st.quat[rid].tolist())  # row-major: yaw of the body x-axis = atan2(r10, r00)
        x, y, _ = st.pos[rid].tolist()
        vx, vy, _ = st.lin[rid].tolist()
        return (x, y, math.atan2(rot[3], rot[0]), vx, vy, float(st.ang[rid, 2]))

    def ground_truth_all(self) -> np.ndarray:
        """(count, 6) rows of ground_truth by robot id; NaN rows for removed robots."""
        st = self._states()
        yaw = np.arctan2(st.rot[:, 1, 0], st.rot[:, 0, 0])  # heading of the body x-axis
        return np.column_stack([st.pos[:, 0], st.pos[:, 1], yaw, st.lin[:, 0], st.lin[:, 1], st.ang[:, 2]])

    def position3(self, robot_id: int) -> np.ndarray:
        self._check(robot_id)
        return self._states().pos[int(robot_id)].copy()

    # -- sensors -----------------------------------------------------------------------------------
    def _ids(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        ids = np.array([int(r) for r in robot_ids], dtype=int)
        for rid in ids.tolist():
            self._check(rid)
        return ids

    def odometry(self, robot_id: int, rng: np.random.Generator) -> tuple[float, float, float, float, float, float]:
        """ground_truth + N(0, odom_noise) on every component (m, rad, m/s, rad/s)."""
        gt = np.array(self.ground_truth(robot_id))
        noisy = gt + rng.normal(0.0, self.params.odom_noise, 6) if self.params.odom_noise > 0 else gt
        noisy[2] = math.atan2(math.sin(noisy[2]), math.cos(noisy[2]))
        return tuple(float(v) for v in noisy)  # type: ignore[return-value]

    def odometry_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids), 6) odometry rows (x, y, yaw, vx, vy, omega), each ground truth + N(0, odom_noise)."""
        ids = self._ids(robot_ids)
        gt = self.ground_truth_all()[ids]
        noisy = gt + rng.normal(0.0, self.params.odom_noise, gt.shape) if self.params.odom_noise > 0 else gt
        noisy[:, 2] = np.arctan2(np.sin(noisy[:, 2]), np.cos(noisy[:, 2]))
        return noisy

    def light(self, robot_id: int, rng: np.random.Generator) -> float:
        """Strongest target light at the top of the body: I = intensity / (1 + (d/d0)^2) + noise, >= 0."""
        self._check(robot_id)
        st, rid = self._states(), int(robot_id)
        rot = p.getMatrixFromQuaternion(st.quat[rid].tolist())
        ez = np.array([rot[2], rot[5], rot[8]])
        i = sensors.light_intensity(st.pos[rid] + ez * self.params.robot_height / 2, self.scenario.targets)
        if self.params.light_noise > 0:
            i += float(rng.normal(0.0, self.params.light_noise))
        return max(0.0, i)

    def light_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids),) light readings (see light), one noise draw per robot."""
        ids = self._ids(robot_ids)
        st = self._states()
        top = st.pos[ids] + st.rot[ids][:, :, 2] * self.params.robot_height / 2  # the sensor on the body's top
        i = sensors.light_intensities(top, self.scenario.targets)
        if self.params.light_noise > 0:
            i = i + rng.normal(0.0, self.params.light_noise, len(ids))
        return np.maximum(i, 0.0)

    def ground(self, robot_id: int) -> bool:
        """Ground sensor: the body's centre is over a target disc."""
        x, y, *_ = self.ground_truth(robot_id)
        return sensors.in_target((x, y), self.scenario.targets)

    def ground_many(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        """(len(ids),) bool ground sensor readings."""
        ids = self._ids(robot_ids)
        return sensors.in_targets(self._states().pos[ids, :2], self.scenario.targets)

    def proximity(self, robot_id: int, rng: np.random.Generator) -> np.ndarray:
        """(proximity_rays,) ranges from the body's edge; proximity_range where nothing was hit."""
        return self.proximity_many([robot_id], rng)[0]

    def proximity_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids), proximity_rays) ranges, all rays of all robots in one rayTestBatch."""
        pr, c = self.params, self._cid
        ids = self._ids(robot_ids)
        if len(ids) == 0:
            return np.zeros((0, len(self.ray_angles)))
        st = self._states()
        start, end = sensors.ray_segments(st.pos[ids], st.rot[ids], self.ray_angles,
                                          pr.robot_radius + sensors.RAY_OFFSET, pr.proximity_range)
        frac = np.ones(len(start))
        for lo in range(0, len(start), _RAY_BATCH):
            hits = p.rayTestBatch(start[lo:lo + _RAY_BATCH].tolist(), end[lo:lo + _RAY_BATCH].tolist(),
                                  physicsClientId=c)
            frac[lo:lo + len(hits)] = [h[2] if h[0] >= 0 else 1.0 for h in hits]
        ranges = frac * pr.proximity_range
        out = sensors.noisy_ranges(ranges, pr.proximity_noise, pr.proximity_range, rng)
        return out.reshape(len(ids), len(self.ray_angles))

    def cliff(self, robot_id: int) -> float:
        """Cliff (drop) sensor: floor distance below the bottom face, cliff_ahead m in front (0 = flat)."""
        return float(self.cliff_many([robot_id])[0])

    def cliff_many(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        """(len(ids),) drops in [0, cliff_range] m, all rays in one rayTestBatch; cliff_range = no floor."""
        pr, c = self.params, self._cid
        ids = self._ids(robot_ids)
        if len(ids) == 0:
            return np.zeros(0)
        st = self._states()
        # start above every wall and obstacle: a ray begun inside a wall sees nothing and read a false drop
        # there; a top above the bottom face (wall, obstacle, robot ahead) reads 0, no drop
        lift = self._wall_top + 1.0
        start, end = sensors.cliff_segments(st.pos[ids], st.rot[ids], pr.cliff_ahead,
                                            pr.robot_height / 2, lift, pr.cliff_range)
        out = np.full(len(ids), pr.cliff_range)
        for lo in range(0, len(ids), _RAY_BATCH):
            hits = p.rayTestBatch(start[lo:lo + _RAY_BATCH].tolist(), end[lo:lo + _RAY_BATCH].tolist(),
                                  physicsClientId=c)
            for k, h in enumerate(hits):
                if h[0] >= 0:
                    out[lo + k] = h[2] * (lift + pr.cliff_range) - lift
        return np.clip(out, 0.0, pr.cliff_range)

    # -- self-assembly links ----------------------------------------------------------------------
    def contact_range(self) -> float:
        return 2 * self.params.robot_radius + self.params.attach_tolerance

    def attach(self, a: int, b: int, hinge: bool = False) -> tuple[bool, str]:
        """Join two touching robots in their current relative pose; refuse (False, reason) otherwise.

        Rigid (the default): a fixed joint, so a chain is one beam that bridges a gap. `hinge`: two ball
        joints on the pair's common horizontal axis, free in pitch only, so a chain bends over a ramp's foot
        and crest and every member keeps its wheels on the ground (docs/assembly.md, "Slopes").
        """
        if a == b:
            return False, f"robot {a} cannot attach to itself"
        for rid in (a, b):
            if not (0 <= rid < len(self._alive)) or not self._alive[rid]:
                return False, f"robot {rid} does not exist"
        key = (min(a, b), max(a, b))
        if key in self._links:
            return False, f"robots {key[0]} and {key[1]} are already linked"
        c = self._cid
        ba, bb = int(self._bodies[a]), int(self._bodies[b])
        pa, qa = p.getBasePositionAndOrientation(ba, physicsClientId=c)
        pb, qb = p.getBasePositionAndOrientation(bb, physicsClientId=c)
        d = float(np.linalg.norm(np.subtract(pa, pb)))
        reach = self.contact_range()
        if d > reach:
            return False, f"robots {a} and {b} are {d:.2f} m apart; contact range is {reach:.2f} m"
        if hinge:
            cons = self._hinge(key, ba, bb, np.asarray(pa), np.asarray(pb))
        else:
            ia_p, ia_q = p.invertTransform(pa, qa)
            # child frame = identity; parent frame = pose of b expressed in a: inv(Ta) * Tb
            rel_p, rel_q = p.multiplyTransforms(ia_p, ia_q, pb, qb)
            cons = (p.createConstraint(ba, -1, bb, -1, p.JOINT_FIXED, [0, 0, 0], rel_p, [0, 0, 0],
                                       parentFrameOrientation=rel_q, childFrameOrientation=[0, 0, 0, 1],
                                       physicsClientId=c),)
        for k in cons:
            p.changeConstraint(k, maxForce=self.params.link_max_force, erp=0.9, physicsClientId=c)
        self._links[key] = cons
        self._set_solver()
        return True, f"robots {key[0]} and {key[1]} {'hinged' if hinge else 'linked'}"

    def _hinge(self, key: tuple[int, int], ba: int, bb: int, pa: np.ndarray, pb: np.ndarray) -> tuple[int, ...]:
        """A drawbar from centre to centre, pinned at each end on a horizontal axis across the pair.

        Free in pitch at both ends, so the bar tilts and the two bodies may stand at different heights: it
        carries push, pull, sideways force and yaw, never one body's weight to the other. (Two ball joints
        straight between the bodies carried weight: in a 10-chain pushed up 25 deg two robots hung on their
        neighbours with no load on their wheels, docs/assembly.md "Slopes".)
        """
        c, r = self._cid, self.params.robot_radius
        along = pb - pa
        yaw = math.atan2(float(along[1]), float(along[0]))
        lateral = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        mid = (pa + pb) / 2
        q = p.getQuaternionFromEuler([0.0, 0.0, yaw])
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[float(np.linalg.norm(along)) / 2, r / 2, 0.005],
                                       physicsClientId=c)
        bar = p.createMultiBody(baseMass=_BAR_MASS, baseCollisionShapeIndex=shape, basePosition=mid.tolist(),
                                baseOrientation=q, physicsClientId=c)
        p.setCollisionFilterGroupMask(bar, -1, 0, 0, physicsClientId=c)  # a gripper arm above the hulls
        ibar = p.invertTransform(mid.tolist(), q)
        out = []
        for body, centre in ((ba, pa), (bb, pb)):
            ib = p.invertTransform(*p.getBasePositionAndOrientation(body, physicsClientId=c))
            for side in (-1.0, 1.0):
                pivot = (centre + side * 0.5 * r * lateral).tolist()
                in_body = p.multiplyTransforms(ib[0], ib[1], pivot, [0, 0, 0, 1])[0]
                in_bar = p.multiplyTransforms(ibar[0], ibar[1], pivot, [0, 0, 0, 1])[0]
                out.append(p.createConstraint(body, -1, bar, -1, p.JOINT_POINT2POINT, [0, 0, 0], in_body, in_bar,
                                              physicsClientId=c))
        self._bars[key] = bar
        # the pair bends at the bar: their hulls must not meet at the top edge in a ramp's foot
        p.setCollisionFilterPair(ba, bb, -1, -1, 0, physicsClientId=c)
        return tuple(out)

    def detach(self, a: int, b: int) -> bool:
        """Remove the link between a and b; False when there was none."""
        key = (min(a, b), max(a, b))
        cons = self._links.pop(key, None)
        if cons is None:
            return False
        for k in cons:
            p.removeConstraint(k, physicsClientId=self._cid)
        bar = self._bars.pop(key, None)
        if bar is not None:
            p.removeBody(bar, physicsClientId=self._cid)
            ba, bb = int(self._bodies[a]), int(self._bodies[b])
            p.setCollisionFilterPair(ba, bb, -1, -1, 1, physicsClientId=self._cid)
        self._set_solver()
        return True

    def _set_solver(self) -> None:
        """Stiff links need more solver iterations than contacts do; pay for them only while links exist."""
        n = self.params.solver_iterations if self._links else self.params.solver_iterations_unlinked
        p.setPhysicsEngineParameter(numSolverIterations=int(n), physicsClientId=self._cid)

    def links(self) -> set[tuple[int, int]]:
        return set(self._links)

    # -- lifetime --------------------------------------------------------------------------------
    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                p.disconnect(physicsClientId=self._cid)
            except p.error:
                pass

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
