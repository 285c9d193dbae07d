"""Messages <-> the pure core: every field the nodes read or write, converted in one place.

Plain functions over message objects (no node, no DDS): test/test_convert.py exercises them directly.
They run for every message, so each is straight-line attribute copying; validation of what neighbours
send stays in collabots_ros.neighbourhood (check_*), called here with the message's fields.
"""
from __future__ import annotations

import math
import struct
import sys
from array import array

import numpy as np
from builtin_interfaces.msg import Time
from collabots_msgs.msg import (
    Chirp,
    PheromoneDeposit,
    RobotState,
    RobotStatus,
    SensorFrame,
    Step,
    StepCommand,
    SwarmGroundTruth,
    WorldStatus,
)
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
from collabots_ros.neighbourhood import (
    Limits,
    Neighbourhood,
    check_chirp,
    check_deposit,
    check_state,
)
from collabots_ros.swarm_key import CHIRP, COMMAND, DEPOSIT, LINK, STATE, STEP, Freshness, SwarmKey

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
def state_reject_reason(m: RobotState, lim: Limits) -> str | None:
    return check_state(m.robot_id, m.x, m.y, m.velocity.linear.x, m.velocity.linear.y, m.velocity.angular.z,
                       m.fitness, m.best_x, m.best_y, m.best_fitness, lim)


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


def chirp_reject_reason(m: Chirp, lim: Limits) -> str | None:
    return check_chirp(m.sender_id, m.origin_id, m.x, m.y, m.target.x, m.target.y, m.target_radius,
                       m.strength, lim, kind=m.kind, hops=m.hops)


def chirp_key(m: Chirp) -> tuple[int, int, int, int]:
    """What makes a chirp the same chirp (it can arrive through two subscriptions while the box moves)."""
    return m.sender_id, m.origin_id, m.seq, m.kind


def chirp_heard(m: Chirp, stamp: float) -> ChirpHeard:
    return ChirpHeard(sender=m.sender_id, origin=m.origin_id, kind=m.kind, x=m.x, y=m.y,
                      target_x=m.target.x, target_y=m.target.y, target_radius=m.target_radius,
                      strength=m.strength, hops=m.hops, seq=m.seq, stamp=stamp)


def deposit_reject_reason(m: PheromoneDeposit, n_places: int, lim: Limits) -> str | None:
    return check_deposit(m.sender_id, m.x, m.y, list(m.edge_from), list(m.edge_to), list(m.amounts),
                         n_places=n_places, lim=lim, deposit_id=m.deposit_id)


def deposit_seq(deposit_id: str) -> int:
    """The seq of a "<sender>:<seq>" deposit id (check_deposit has made sure of the form); 0 otherwise."""
    _, _, seq = deposit_id.partition(":")
    return int(seq) if seq.isdigit() and seq.isascii() else 0


def deposit_from_msg(m: PheromoneDeposit) -> Deposit:
    return Deposit(deposit_id=m.deposit_id, sender=str(m.sender_id), edges=list(zip(m.edge_from, m.edge_to)),
                   amounts=list(m.amounts), hops=float(m.hops))


# --- the swarm key: what is signed, signing, verifying (collabots_ros/swarm_key.py) ----------------
# every field a receiver reads, little-endian, fixed part first, then the bounded arrays and strings
_STATE_FIXED = struct.Struct("<iIIdd7d6dB4d??4dd")
_CHIRP_FIXED = struct.Struct("<iIIddIIB3dddB")
_DEPOSIT_FIXED = struct.Struct("<iIIddIHH")
_LITTLE = sys.byteorder == "little"


def _packed(typecode: str, values) -> bytes:
    a = values if isinstance(values, array) and values.typecode == typecode else array(typecode, values)
    if not _LITTLE:
        a = array(typecode, a)
        a.byteswap()
    return len(a).to_bytes(4, "little") + a.tobytes()


def _text(s: str) -> bytes:
    b = s.encode()
    return len(b).to_bytes(4, "little") + b


def state_signed(m: RobotState) -> bytes:
    p, q, v, w = m.pose.position, m.pose.orientation, m.velocity.linear, m.velocity.angular
    return (_STATE_FIXED.pack(m.header.stamp.sec, m.header.stamp.nanosec, m.robot_id, m.x, m.y,
                              p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z, m.layer,
                              m.fitness, m.best_x, m.best_y, m.best_fitness, m.on_target, m.target_known,
                              m.target_x, m.target_y, m.target_radius, m.perimeter_angle, m.heading_vote)
            + _packed("I", m.links) + _text(m.header.frame_id))


def chirp_signed(m: Chirp) -> bytes:
    t = m.target
    return (_CHIRP_FIXED.pack(m.header.stamp.sec, m.header.stamp.nanosec, m.sender_id, m.x, m.y, m.origin_id,
                              m.seq, m.kind, t.x, t.y, t.z, m.target_radius, m.strength, m.hops)
            + _text(m.header.frame_id))


def deposit_signed(m: PheromoneDeposit) -> bytes:
    return (_DEPOSIT_FIXED.pack(m.header.stamp.sec, m.header.stamp.nanosec, m.sender_id, m.x, m.y, m.seq,
                                m.hops, m.relay_hops)
            + _text(m.deposit_id) + _packed("I", m.path) + _packed("I", m.edge_from) + _packed("I", m.edge_to)
            + _packed("d", m.amounts) + _text(m.header.frame_id))


_STEP_FIXED = struct.Struct("<iII???II")
_COMMAND_FIXED = struct.Struct("<IIBQddIII?")


def step_signed(m: Step) -> bytes:
    return (_STEP_FIXED.pack(m.header.stamp.sec, m.header.stamp.nanosec, m.period, m.announce, m.stop, m.observe,
                             m.robot_processes, m.listeners)
            + b"".join(_packed("I", a) for a in (m.robot_ids, m.counted_ids, m.states_sent, m.chirps_sent,
                                                 m.deposits_sent, m.hello_ids, m.ready_ids))
            + _text(m.header.frame_id))


def command_signed(m: StepCommand) -> bytes:
    return (_COMMAND_FIXED.pack(m.robot_id, m.period, m.phase, m.process_id, m.v, m.omega, m.states_sent,
                                m.chirps_sent, m.deposits_sent, m.stop)
            + _packed("I", m.link_other) + _packed("B", [int(b) for b in m.link_attach])
            + _packed("B", [int(b) for b in m.link_hinge]) + _packed("I", m.remove_ids))


_SIGNED = {RobotState: (STATE, state_signed), Chirp: (CHIRP, chirp_signed), PheromoneDeposit: (DEPOSIT, deposit_signed),
           Step: (STEP, step_signed), StepCommand: (COMMAND, command_signed)}


def sign(key: SwarmKey | None, m):
    """m with its mac set (unchanged without a key); the last change before publishing."""
    if key is not None:
        kind, signed = _SIGNED[type(m)]
        m.mac = key.tag(kind, signed(m))
    return m


_LINK_FIXED = struct.Struct("<II??iI")


def link_signed(req) -> bytes:
    return _LINK_FIXED.pack(req.robot_a, req.robot_b, req.attach, req.hinge, req.stamp.sec, req.stamp.nanosec)


def sign_link(key: SwarmKey | None, req):
    """A /world/link request with its tag (unchanged without a key)."""
    if key is not None:
        req.mac = key.tag(LINK, link_signed(req))
    return req


def _tag_reason(key: SwarmKey, kind: bytes, body: bytes, mac, unsigned: str = "unsigned message") -> str | None:
    """The first check of every signed message: a tag there and right (None), else why not."""
    if len(mac) == 0:
        return unsigned
    return None if key.verifies(kind, body, bytes(mac)) else "bad MAC"


def link_reject_reason(key: SwarmKey | None, req, last: dict[int, float], now: float, window: float) -> str | None:
    """Why a /world/link request fails the swarm key, or None (without a key: None). `last`: the newest
    accepted stamp per requesting robot (updated here): a replay is no newer than it."""
    if key is None:
        return None
    if reason := _tag_reason(key, LINK, link_signed(req), req.mac, "unsigned request"):
        return reason
    t = req.stamp.sec + req.stamp.nanosec * 1e-9
    if abs(now - t) > window:
        return "stamp outside the replay window"
    if t <= last.get(int(req.robot_a), -math.inf):
        return "replayed or reordered request"
    last[int(req.robot_a)] = t
    return None


def lockstep_reject_reason(key: SwarmKey | None, m) -> str | None:
    """Why a Step or StepCommand fails the swarm key, or None (without a key: None). No replay window: a
    period already stepped is ignored by its receiver anyway, and a repeat of one in progress changes nothing."""
    if key is None:
        return None
    kind, signed = _SIGNED[type(m)]
    return _tag_reason(key, kind, signed(m), m.mac)


def stamp_seconds(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def auth_reject_reason(key: SwarmKey | None, fresh: Freshness, m, now: float) -> str | None:
    """Why a swarm message fails the swarm key, or None. "" = a duplicate RobotState (drop, do not count).
    Without a key everything passes (and macs are ignored)."""
    if key is None:
        return None
    kind, signed = _SIGNED[type(m)]
    if reason := _tag_reason(key, kind, signed(m), m.mac):
        return reason
    if kind == STATE:
        return fresh.state(m.robot_id, stamp_seconds(m), now)
    return fresh.from_sender(m.sender_id, stamp_seconds(m), now)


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


# --- what the world's sensors say --------------------------------------------------------------
def odometry(rid: int, stamp: Time, x: float, y: float, yaw: float, vx: float, vy: float, wz: float) -> Odometry:
    m = Odometry()
    m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", f"robot_{rid}/base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = yaw_quat(yaw)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = vx, vy, wz
    return m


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


def frame_scan(f: SensorFrame) -> LaserScan:
    """The proximity reading of a lockstep SensorFrame, as the LaserScan the free-running world sends."""
    s = LaserScan()
    s.header.stamp, s.header.frame_id = f.header.stamp, f"robot_{f.robot_id}/base_link"
    s.angle_min, s.angle_increment = f.angle_min, f.angle_increment
    s.angle_max = f.angle_min + f.angle_increment * max(len(f.ranges) - 1, 0)
    s.range_min, s.range_max = f.range_min, f.range_max
    s.ranges = f.ranges
    return s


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
