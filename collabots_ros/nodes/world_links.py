"""The world's physical links between touching bodies (self-assembly): the /world/link service (free-running;
refused in lockstep, where the robots' StepCommands carry their requests, and without a valid tag under the
swarm key) and the attach or detach itself. Part of nodes/world.py's WorldNode."""
from __future__ import annotations

from collabots_msgs.srv import Link

from collabots_ros.trust import signing

LINK_WINDOW = 5.0  # sim s: with the swarm key, a link request stamped further from the world's clock is refused


class WorldLinks:
    """The link side of WorldNode."""

    def _on_link(self, req: Link.Request, res: Link.Response) -> Link.Response:
        if self.lockstep:  # the robots' links come in their StepCommands, in a fixed order; anyone else's would not
            res.success, res.message = False, "lockstep: links are requested in the robots' StepCommands"
            return res
        if reason := signing.link_reject_reason(self.swarm_key, req, self.link_stamps, self.world.sim_time,
                                                LINK_WINDOW):
            self.refused_by_key[reason] = self.refused_by_key.get(reason, 0) + 1
            res.success, res.message = False, f"swarm key: {reason}"
            return res
        with self.lock:
            if req.attach:
                res.success, res.message = self.world.attach(int(req.robot_a), int(req.robot_b), hinge=bool(req.hinge))
            else:
                res.success = self.world.detach(int(req.robot_a), int(req.robot_b))
                res.message = (f"robots {req.robot_a} and {req.robot_b} released" if res.success
                               else f"robots {req.robot_a} and {req.robot_b} were not linked")
        self.get_logger().info(f"link request {req.robot_a}-{req.robot_b} attach={req.attach} hinge={req.hinge}: "
                               f"{res.message}")
        return res

    def _link(self, a: int, b: int, attach: bool, hinge: bool) -> tuple[bool, str]:
        if attach:
            ok, msg = self.world.attach(a, b, hinge=hinge)
        else:
            ok = self.world.detach(a, b)
            msg = f"robots {a} and {b} released" if ok else f"robots {a} and {b} were not linked"
        self.get_logger().info(f"link request {a}-{b} attach={attach} hinge={hinge}: {msg}")
        return ok, msg
