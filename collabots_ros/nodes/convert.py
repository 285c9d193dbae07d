"""Messages <-> the pure core: every field the nodes read or write, converted in one place.

Plain functions over message objects (no node, no DDS): test/test_convert.py exercises them directly.
They run for every message, so each is straight-line attribute copying. What a neighbour sends is checked
before it is converted, in collabots_ros.trust (plausibility, signing); what the world's sensors say is
world_convert's.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus, SensorFrame
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Illuminance, LaserScan, Range

from collabots_ros.behaviour.perception import (
    Action,
    Advertised,
    ChirpHeard,
    ChirpOut,
    Neighbour,
    Perception,
)
from collabots_ros.core.pheromone import Deposit
from collabots_ros.trust.neighbourhood import Neighbourhood

MAX_LINKS = 16  # link ids read from one RobotState; a chain member has two


# --- time and orientation ----------------------------------------------------------------------
def to_time(t: float) -> Time:
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)  # 12.9999999999 is 13 s, not 12
    return Time(sec=sec, nanosec=nanosec)


def yaw_quat(yaw: float) -> tuple[float, float]:
    """(z, w) of the quaternion of a rotation by yaw about z."""
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quat_to_yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


# --- what a robot hears from its neighbours ----------------------------------------------------
def neighbour_from_state(m: RobotState, stamp: float, max_robot_id: int) -> Neighbour:
    """A checked RobotState as the controller sees it (NaN where the sender says 'none')."""
    target_ok = m.target_known and math.isfinite(m.target_x) and math.isfinite(m.target_y)
    return Neighbour(
        robot_id=m.robot_id, x=m.x, y=m.y, vx=m.velocity.linear.x, vy=m.velocity.linear.y,
        layer=m.layer, stamp=stamp, fitness=m.best_fitness, best_x=m.best_x, best_y=m.best_y,
        on_target=m.on_target, perimeter_angle=m.perimeter_angle if math.isfinite(m.perimeter_angle) else math.nan,
        target_x=m.target_x if target_ok else math.nan, target_y=m.target_y if target_ok else math.nan,
        # links name robots by id: anything else is dropped, not trusted
        links=tuple(int(i) for i in m.links[:MAX_LINKS] if int(i) <= max_robot_id and int(i) != m.robot_id),
        heading_vote=m.heading_vote if math.isfinite(m.heading_vote) else math.nan)


def chirp_key(m: Chirp) -> tuple[int, int, int, int]:
    """What makes a chirp the same chirp (it can arrive through two subscriptions while the box moves)."""
    return m.sender_id, m.origin_id, m.seq, m.kind


def chirp_heard(m: Chirp, stamp: float) -> ChirpHeard:
    return ChirpHeard(sender=m.sender_id, origin=m.origin_id, kind=m.kind, x=m.x, y=m.y,
                      target_x=m.target.x, target_y=m.target.y, target_radius=m.target_radius,
                      strength=m.strength, hops=m.hops, seq=m.seq, stamp=stamp)


def deposit_seq(deposit_id: str) -> int:
    """The seq of a "<sender>:<seq>" deposit id (check_deposit has made sure of the form); 0 otherwise."""
    _, _, seq = deposit_id.partition(":")
    return int(seq) if seq.isdigit() and seq.isascii() else 0


def deposit_from_msg(m: PheromoneDeposit) -> Deposit:
    return Deposit(deposit_id=m.deposit_id, sender=str(m.sender_id), edges=list(zip(m.edge_from, m.edge_to)),
                   amounts=list(m.amounts), hops=float(m.hops))


# --- own sensors -------------------------------------------------------------------------------
def light_reading(m: Illuminance) -> float:
    return m.illuminance if math.isfinite(m.illuminance) else 0.0


def cliff_reading(m: Range) -> float:
    """m of drop ahead; nan for a reading that is not one."""
    return float(m.range) if math.isfinite(m.range) and m.range >= 0.0 else math.nan


def odom_xy(m: Odometry) -> tuple[float, float]:
    pos = m.pose.pose.position
    return pos.x, pos.y


def scan_arrays(m: LaserScan | None) -> tuple[np.ndarray, np.ndarray, float]:
    """(ranges, angles, range_max); a non-finite range reads as nothing within range_max."""
    if m is None or not m.ranges:
        return np.zeros(0), np.zeros(0), 1.0
    ranges = np.asarray(m.ranges, dtype=float)
    angles = m.angle_min + m.angle_increment * np.arange(len(ranges))
    range_max = float(m.range_max)
    return np.where(np.isfinite(ranges), ranges, range_max), angles, range_max


def perception(t: float, odom: Odometry, scan: LaserScan | None, light: float, on_target: bool, cliff: float,
               neighbours: dict[int, Neighbour], chirps: list[ChirpHeard]) -> Perception:
    pos, tw = odom.pose.pose.position, odom.twist.twist
    ranges, angles, range_max = scan_arrays(scan)
    return Perception(t=t, x=pos.x, y=pos.y, yaw=quat_to_yaw(odom.pose.pose.orientation),
                      vx=tw.linear.x, vy=tw.linear.y, omega=tw.angular.z, ranges=ranges, ray_angles=angles,
                      range_max=range_max, light=light, on_target=on_target, neighbours=neighbours,
                      chirps=chirps, cliff=cliff)


# --- what a robot says -------------------------------------------------------------------------
def twist(v: float, omega: float) -> Twist:
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = float(v), float(omega)
    return cmd


def robot_state(robot_id: int, odom: Odometry, light: float, action: Action | None, on_target: bool) -> RobotState:
    """RobotState on /swarm/pose: the pose and velocity from odometry, the rest from the last Action."""
    pos = odom.pose.pose.position
    m = RobotState(robot_id=robot_id, x=pos.x, y=pos.y)
    m.header.stamp = odom.header.stamp
    m.header.frame_id = "world"
    m.pose = odom.pose.pose
    m.velocity = odom.twist.twist
    m.fitness = float(light)
    st = action.state if action is not None else Advertised(on_target=on_target)
    m.layer = int(action.layer) if action is not None else RobotState.LAYER_WANDER
    m.on_target = bool(st.on_target)  # a robot probing the disc claims it even while briefly off it
    m.best_x, m.best_y, m.best_fitness = float(st.best_x), float(st.best_y), float(st.fitness)
    m.target_known = st.target_known
    if m.target_known:
        m.target_x, m.target_y = float(st.target_x), float(st.target_y)
        m.target_radius = float(st.target_radius) if math.isfinite(st.target_radius) else 0.0
    m.perimeter_angle = float(st.perimeter_angle)
    m.links = [int(i) for i in st.links]
    m.heading_vote = float(st.heading_vote)
    return m


def chirp_msg(robot_id: int, x: float, y: float, c: ChirpOut, stamp: Time) -> Chirp:
    m = Chirp(sender_id=robot_id, x=x, y=y, origin_id=int(c.origin), seq=int(c.seq), kind=int(c.kind),
              target_radius=float(c.target_radius), strength=float(min(max(c.strength, 0.0), 1.0)),
              hops=int(min(c.hops, 255)))
    m.header.stamp = stamp
    m.header.frame_id = "world"
    m.target.x, m.target.y = float(c.target_x), float(c.target_y)
    return m


U16, U32 = 0xFFFF, 0xFFFFFFFF


def deposit_msg(robot_id: int, x: float, y: float, dep: Deposit, path: list[int], stamp: Time,
                relay_hops: int = 0) -> PheromoneDeposit:
    """A deposit (an own one, or a heard one relayed): every integer is clamped to its field's type, so that
    no value taken from a neighbour can make the publish fail (rclpy refuses an out-of-range int)."""
    m = PheromoneDeposit(sender_id=robot_id, x=x, y=y, deposit_id=dep.deposit_id,
                         seq=min(max(deposit_seq(dep.deposit_id), 0), U32),
                         path=[int(v) for v in path[:1024]],
                         edge_from=[a for a, _ in dep.edges], edge_to=[b for _, b in dep.edges],
                         amounts=[float(a) for a in dep.amounts], hops=min(max(len(path) - 1, 0), U16),
                         relay_hops=min(max(int(relay_hops), 0), U16))
    m.header.stamp = stamp
    m.header.frame_id = "world"
    return m


def robot_status(robot_id: int, hood: Neighbourhood, filter_updates: int, now: float, stamp: Time) -> RobotStatus:
    m = RobotStatus(robot_id=robot_id, delivered=hood.delivered, out_of_range=hood.out_of_range,
                    rejected=hood.rejected, filter_updates=filter_updates, neighbours=hood.recent(now),
                    heard=sorted(hood.heard)[:1024])  # RobotStatus's bound
    m.header.stamp = stamp
    return m


# --- the world's odometry (free-running on odom, in lockstep from the SensorFrame) ---------------
def odometry(rid: int, stamp: Time, x: float, y: float, yaw: float, vx: float, vy: float, wz: float) -> Odometry:
    m = Odometry()
    m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", f"robot_{rid}/base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = yaw_quat(yaw)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = vx, vy, wz
    return m


def frame_scan(f: SensorFrame) -> LaserScan:
    """The proximity reading of a lockstep SensorFrame, as the LaserScan the free-running world sends."""
    s = LaserScan()
    s.header.stamp, s.header.frame_id = f.header.stamp, f"robot_{f.robot_id}/base_link"
    s.angle_min, s.angle_increment = f.angle_min, f.angle_increment
    s.angle_max = f.angle_min + f.angle_increment * max(len(f.ranges) - 1, 0)
    s.range_min, s.range_max = f.range_min, f.range_max
    s.ranges = f.ranges
    return s
