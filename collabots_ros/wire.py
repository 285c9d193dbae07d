"""What the raw bytes of a serialized swarm message say before it is deserialised. Pure (no rclpy).

Every swarm message (RobotState, Chirp, PheromoneDeposit) begins Header, uint32 id, float64 x, float64 y: the
neighbour screen reads the sender and its position from there (nodes/filtered.py), lockstep its stamp
(collabots_ros/lockstep.py).
"""
from __future__ import annotations

import struct

TOPICS = ("/swarm/pose", "/swarm/chirp", "/swarm/pheromone")  # RobotState, Chirp, PheromoneDeposit
MAX_FRAME_ID = 65  # Header.frame_id is string<=64, plus its NUL
NS = 1_000_000_000


def sender(data: bytes) -> tuple[int, float, float] | None:
    """(id, x, y) of a serialized swarm message (Header, uint32 id, float64 x, float64 y, ...), or None when
    the bytes are not plain CDR (XCDR1) of that shape: the full deserialisation then decides."""
    if len(data) < 24 or data[0] != 0 or data[1] not in (0, 1):
        return None
    order = "<" if data[1] == 1 else ">"
    n = struct.unpack_from(order + "I", data, 12)[0]  # frame_id length, after the stamp (payload offset 8)
    if n > MAX_FRAME_ID:
        return None
    q = (12 + n + 3) & ~3  # payload offset of the uint32 id (4-aligned), after the frame_id's chars
    p = (q + 4 + 7) & ~7  # x: float64, 8-aligned in XCDR1
    if len(data) < 4 + p + 16:
        return None
    return (struct.unpack_from(order + "I", data, 4 + q)[0], *struct.unpack_from(order + "dd", data, 4 + p))


def stamp_ns(data: bytes) -> int | None:
    """The header stamp (ns) of a serialized message that starts with a Header (int32 sec, uint32 nanosec)."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec * NS + nsec
