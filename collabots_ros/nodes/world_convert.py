"""What the world node says, as messages: its sensors (free-running), the lockstep SensorFrame, the ground
truth and its status. Plain functions over message objects (no node, no DDS), like collabots_ros.nodes.convert,
whose robot side reads them.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from collabots_msgs.msg import SensorFrame, SwarmGroundTruth, WorldStatus
from sensor_msgs.msg import Illuminance, LaserScan, Range

from collabots_ros.nodes.convert import to_time


def proximity_scan(rid: int, stamp: Time, angles: np.ndarray, ranges: np.ndarray, range_min: float,
                   range_max: float) -> LaserScan:
    """ranges are from the body centre; range_min is the hull, range_max the rays' reach."""
    s = LaserScan()
    s.header.stamp, s.header.frame_id = stamp, f"robot_{rid}/base_link"
    s.angle_min = float(angles[0])
    s.angle_increment = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
    s.angle_max = float(angles[-1])
    s.range_min, s.range_max = range_min, range_max
    s.ranges = ranges.astype(float).tolist()
    return s


def illuminance(rid: int, stamp: Time, value: float) -> Illuminance:
    m = Illuminance()
    m.header.stamp, m.header.frame_id = stamp, f"robot_{rid}/base_link"
    m.illuminance = value
    return m


def cliff_range(rid: int, stamp: Time, drop: float, max_range: float) -> Range:
    """range = the floor's distance below the bottom face (the drop); max_range = nothing within reach."""
    c = Range()
    c.header.stamp, c.header.frame_id = stamp, f"robot_{rid}/cliff"
    c.radiation_type = Range.INFRARED
    c.field_of_view = 0.0  # one ray, straight down the body's -z, cliff_ahead in front of the centre
    c.min_range, c.max_range = 0.0, float(max_range)
    c.range = float(drop)
    return c


def sensor_frame(rid: int, period: int, stamp: Time, fresh: int, odom, ranges: np.ndarray | None, angles: np.ndarray,
                 range_min: float, range_max: float, light: float, ground: bool, cliff: float, cliff_max: float,
                 links: list[tuple[int, bool, bool, str]]) -> SensorFrame:
    """Lockstep: one robot's readings of one period (odom = x, y, yaw, vx, vy, wz; links = the answers to its
    link requests: other, attach, ok, message)."""
    f = SensorFrame(period=period, robot_id=rid, fresh=fresh, light=float(light), ground=bool(ground),
                    cliff=float(cliff), cliff_max=float(cliff_max), range_min=float(range_min),
                    range_max=float(range_max))
    f.header.stamp, f.header.frame_id = stamp, "world"
    f.x, f.y, f.yaw, f.vx, f.vy, f.omega = (float(v) for v in odom)
    if ranges is not None:
        f.ranges = ranges.astype(np.float32)
        f.angle_min = float(angles[0])
        f.angle_increment = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
    if links:
        f.link_other = [int(o) for o, _, _, _ in links]
        f.link_attach = [bool(a) for _, a, _, _ in links]
        f.link_ok = [bool(ok) for _, _, ok, _ in links]
        f.link_message = next((msg for _, _, ok, msg in links if not ok), "")[:64]
    return f


def ground_truth(stamp: Time, ids: list[int], gt: np.ndarray) -> SwarmGroundTruth:
    """gt rows by robot id: x, y, yaw, vx, vy."""
    m = SwarmGroundTruth()
    m.header.stamp, m.header.frame_id = stamp, "world"
    m.robot_ids = ids
    m.x, m.y, m.yaw = gt[ids, 0].tolist(), gt[ids, 1].tolist(), gt[ids, 2].tolist()
    m.vx, m.vy = gt[ids, 3].tolist(), gt[ids, 4].tolist()
    return m


def world_status(t: float, wall: float, rtf: float, target_rtf: float, spawned: int, active: int,
                 links: list[tuple[int, int]]) -> WorldStatus:
    m = WorldStatus(sim_time=t, wall_time=wall, real_time_factor=rtf, target_real_time_factor=target_rtf,
                    robots_spawned=spawned, robots_active=active)
    m.header.stamp = to_time(t)
    m.links_a, m.links_b = [a for a, _ in links], [b for _, b in links]
    return m
