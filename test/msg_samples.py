"""One instance of every collabots_msgs type with every field set to a non-default value."""
from __future__ import annotations

import math

from collabots_msgs.msg import (
    Chirp,
    PheromoneDeposit,
    RobotState,
    RobotStatus,
    WorldStatus,
)
from collabots_msgs.srv import Link


def _header(msg, sec: int, frame: str = "world"):
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = 123_456_789
    msg.header.frame_id = frame
    return msg


def samples() -> dict[str, object]:
    s = _header(RobotState(), 11)
    s.robot_id, s.x, s.y = 3, 1.25, -2.5
    s.pose.position.x, s.pose.position.y, s.pose.position.z = 1.25, -2.5, 0.03
    s.pose.orientation.z, s.pose.orientation.w = math.sin(0.4), math.cos(0.4)
    s.velocity.linear.x, s.velocity.linear.y, s.velocity.angular.z = 0.1, -0.05, 0.7
    s.layer = RobotState.LAYER_PERIMETER
    s.fitness, s.best_x, s.best_y, s.best_fitness = 0.42, 3.0, 4.0, 0.9
    s.on_target, s.target_known = True, True
    s.target_x, s.target_y, s.target_radius, s.perimeter_angle = 5.0, 6.0, 0.5, 1.1
    s.links, s.heading_vote = [1, 7], 0.3
    s.mac = bytes(range(32))

    d = _header(PheromoneDeposit(), 12)
    d.sender_id, d.x, d.y, d.deposit_id, d.seq = 4, 2.0, 3.0, "4:17", 17
    d.path, d.edge_from, d.edge_to = [0, 5, 9], [0, 5], [5, 9]
    d.amounts, d.hops, d.relay_hops = [0.9, 0.81], 2, 1
    d.mac = bytes(range(1, 33))

    c = _header(Chirp(), 13)
    c.sender_id, c.x, c.y, c.origin_id, c.seq = 5, 0.5, 0.75, 2, 8
    c.kind = Chirp.ASSEMBLE
    c.target.x, c.target.y, c.target.z = 6.0, 7.0, 0.0
    c.target_radius, c.strength, c.hops = 0.5, 0.81, 2
    c.mac = bytes(range(2, 34))

    st = _header(RobotStatus(), 14)
    st.robot_id, st.delivered, st.out_of_range, st.rejected = 6, 1000, 20, 3
    st.filter_updates, st.neighbours, st.heard = 7, 2, [1, 2, 3]

    w = _header(WorldStatus(), 15)
    w.sim_time, w.wall_time, w.real_time_factor, w.target_real_time_factor = 15.5, 7.0, 2.2, 0.0
    w.robots_spawned, w.robots_active, w.links_a, w.links_b = 12, 11, [1], [2]

    req = Link.Request(robot_a=1, robot_b=2, attach=True)
    res = Link.Response(success=False, message="robots 1 and 2 are 0.83 m apart")
    return {"RobotState": s, "PheromoneDeposit": d, "Chirp": c, "RobotStatus": st,
            "WorldStatus": w, "Link_Request": req, "Link_Response": res}


TOPIC_TYPES = {"RobotState": RobotState, "PheromoneDeposit": PheromoneDeposit, "Chirp": Chirp,
               "RobotStatus": RobotStatus, "WorldStatus": WorldStatus}
