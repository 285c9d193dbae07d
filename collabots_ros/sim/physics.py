"""The pybullet world: robot bodies, their sensors, the drive and self-assembly links, on a scenario's
static world (sim.terrain: floor, walls, obstacles, difficult zones).

The World is physics and sensors only; it takes no decision for a robot. A thin ROS node calls
`set_command` when a cmd_vel arrives and `step` every tick, and reads the sensors for each robot.
The drive law (why not wheels: a traction force capped by the motor and by mu N) is sim.drive, pure
numpy; this class reads the bodies' states for it and applies its forces. Its sensor reads are
sim.world_sensors (formulas: sim.sensors), its self-assembly links sim.links, its constants
sim.world_params.WorldParams.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Self

import numpy as np
import pybullet as p

from collabots_ros.sim import SimError, sensors, terrain
from collabots_ros.sim.drive import GRAVITY, DriveLimits, drive
from collabots_ros.sim.links import BodyLinks
from collabots_ros.sim.scenario import Scenario
from collabots_ros.sim.world_params import WorldParams
from collabots_ros.sim.commands import WorldCommands, check_spacing, start_yaws
from collabots_ros.sim.world_sensors import WorldSensors

__all__ = ["GRAVITY", "World", "WorldParams"]

# m, the bevel of the body's bottom edge: 2 cm in, 5 mm up (14 deg). A 45 deg 1 x 1 cm chamfer stopped
# 7 of 80 straight runs on 3 mm roughness: a terrain vertex against a 45 deg face needs m g tan 45 = 4.9 N
# of push, over max_drive_force; at 14 deg it is 1.2 N (docs/simulation.md)
_BEVEL_IN, _BEVEL_UP = 0.02, 0.005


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


class World(WorldCommands, WorldSensors):
    """One pybullet physics client holding one scenario's world and its robots (sensor reads: world_sensors.py)."""

    def __init__(self, scenario: Scenario, params: WorldParams | None = None, gui: bool = False) -> None:
        self.scenario = scenario
        self.params = params if params is not None else WorldParams()
        pr = self.params
        check_spacing(scenario, pr)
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
        n = scenario.robots.count
        self._init_commands(n)
        self._bodies = np.full(n, -1, dtype=int)
        self._body_to_rid: dict[int, int] = {}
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
        self._links = BodyLinks(c, pr)  # self-assembly links between the bodies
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
        yaws = start_yaws(self.scenario, len(pts), yaws)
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
        return int(self._bodies[self._live(robot_id)])

    def remove_robot(self, robot_id: int) -> None:
        """The robot disappears (its node is gone for good); its links go with it."""
        body = self._check(robot_id)
        for pair in [pr for pr in self._links.pairs if robot_id in pr]:
            self.detach(*pair)
        p.removeBody(body, physicsClientId=self._cid)
        self._held = [h for h in self._held if h[0] != body]
        self._cache = None
        self._alive[robot_id] = False
        del self._body_to_rid[body]
        self._index_bodies()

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
        st = self._states()
        # a robot whose commands stop coming stops: target (0, 0) after cmd_timeout
        v_target, w_target = self._fresh_targets(ids)
        rot = st.rot[ids]
        out = drive(self._limits, v_target, w_target,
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

    # -- self-assembly links (sim.links) ------------------------------------------------------------
    def contact_range(self) -> float:
        return self._links.contact_range()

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
        return self._links.attach(a, b, int(self._bodies[a]), int(self._bodies[b]), hinge)

    def detach(self, a: int, b: int) -> bool:
        """Remove the link between a and b; False when there was none."""
        return self._links.detach(a, b, self._bodies)

    def links(self) -> set[tuple[int, int]]:
        return set(self._links.pairs)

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
