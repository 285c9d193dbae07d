"""Self-assembly links between robot bodies in the pybullet world (World.attach/detach, physics.py): rigid,
a fixed joint, so a chain is one beam that bridges a gap; or hinged, a drawbar pinned on a horizontal axis
across the pair, so a chain bends over a ramp's foot and crest. Stiff links cost solver iterations: they
are paid for only while a link exists."""
from __future__ import annotations

import math

import numpy as np
import pybullet as p

from collabots_ros.sim.world_params import WorldParams

_BAR_MASS = 0.05  # kg, a hinged pair's drawbar (a tenth of a robot: the solver copes with the mass ratio)


class BodyLinks:
    """The links of one pybullet client's robots, by pair (lower robot id first) -> constraint ids."""

    def __init__(self, cid: int, params: WorldParams) -> None:
        self._cid, self.params = cid, params
        self.pairs: dict[tuple[int, int], tuple[int, ...]] = {}  # pair -> its constraint ids
        self.bars: dict[tuple[int, int], int] = {}  # hinged pair -> the body of its drawbar

    def contact_range(self) -> float:
        return 2 * self.params.robot_radius + self.params.attach_tolerance

    def attach(self, a: int, b: int, ba: int, bb: int, hinge: bool) -> tuple[bool, str]:
        """Join robots a and b (bodies ba, bb, both alive) in their current relative pose; (False, reason)
        when they are already linked or not touching."""
        key = (min(a, b), max(a, b))
        if key in self.pairs:
            return False, f"robots {key[0]} and {key[1]} are already linked"
        c = self._cid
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
        self.pairs[key] = cons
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
        self.bars[key] = bar
        # the pair bends at the bar: their hulls must not meet at the top edge in a ramp's foot
        p.setCollisionFilterPair(ba, bb, -1, -1, 0, physicsClientId=c)
        return tuple(out)

    def detach(self, a: int, b: int, bodies: np.ndarray) -> bool:
        """Remove the link between robots a and b (bodies: robot id -> body); False when there was none."""
        key = (min(a, b), max(a, b))
        cons = self.pairs.pop(key, None)
        if cons is None:
            return False
        for k in cons:
            p.removeConstraint(k, physicsClientId=self._cid)
        bar = self.bars.pop(key, None)
        if bar is not None:
            p.removeBody(bar, physicsClientId=self._cid)
            ba, bb = int(bodies[a]), int(bodies[b])
            p.setCollisionFilterPair(ba, bb, -1, -1, 1, physicsClientId=self._cid)
        self._set_solver()
        return True

    def _set_solver(self) -> None:
        """Stiff links need more solver iterations than contacts do; pay for them only while links exist."""
        n = self.params.solver_iterations if self.pairs else self.params.solver_iterations_unlinked
        p.setPhysicsEngineParameter(numSolverIterations=int(n), physicsClientId=self._cid)
