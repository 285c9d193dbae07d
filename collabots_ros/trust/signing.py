"""The swarm key on the wire: which bytes of each signed message are tagged, signing, and why a message fails.

Every field a receiver reads is under the tag (test/test_convert.py changes each in turn). Plain functions over
message objects, no rclpy; the tag itself and the freshness rules are collabots_ros.trust.swarm_key's.
"""
from __future__ import annotations

import math
import struct
import sys
from array import array

from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, Step, StepCommand, StepCommands

from collabots_ros.trust.swarm_key import CHIRP, COMMAND, COMMANDS, DEPOSIT, LINK, STATE, STEP, Freshness, SwarmKey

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


def commands_signed(m: StepCommands) -> bytes:
    return (struct.pack("<IQ", m.period, m.process_id)
            + b"".join(_packed("I", a) for a in (m.robot_ids, m.states_sent, m.chirps_sent, m.deposits_sent))
            + _packed("d", m.v) + _packed("d", m.omega) + _packed("B", m.link_count) + _packed("I", m.link_other)
            + _packed("B", [int(b) for b in m.link_attach]) + _packed("B", [int(b) for b in m.link_hinge]))


_SIGNED = {RobotState: (STATE, state_signed), Chirp: (CHIRP, chirp_signed), PheromoneDeposit: (DEPOSIT, deposit_signed),
           Step: (STEP, step_signed), StepCommand: (COMMAND, command_signed), StepCommands: (COMMANDS, commands_signed)}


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
    """Why a Step, StepCommand or StepCommands fails the swarm key, or None (without a key: None). No replay window: a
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
