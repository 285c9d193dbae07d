"""The swarm key: an HMAC-SHA256 tag on every swarm message (RobotState, Chirp, PheromoneDeposit), and the
freshness rules that make a recorded message useless to replay. Pure: no rclpy; collabots_ros.trust.signing
packs a message's fields into the bytes signed here.

DDS-Security is compiled out of the Fast DDS wheels, so this is the swarm's own authentication: one
shared key (a file, never a parameter value: parameters are readable by anyone on the domain and show in
command lines), one tag per message over a kind byte, its fields and its sender id. A robot with the key
drops, and counts, every message whose tag is missing or wrong, and every message stamped outside
`window` sim s of its own clock; inside the window, a replayed copy is a duplicate (chirps by (sender,
origin, seq, kind), deposits by deposit_id, RobotStates by a per-sender stamp that must increase).
What this does not stop (a key holder can speak for any id; no confidentiality): docs/security.md.
"""
from __future__ import annotations

import hashlib
import hmac
from dataclasses import dataclass, field
from pathlib import Path

MAC_BYTES = 32  # SHA-256; the messages' `uint8[<=32] mac`
MIN_KEY_BYTES = 16
# what a keyed node answers `ros2 param set`: anyone on the domain can call the parameter services
KEYED_PARAMS_REFUSED = ("swarm key on: run-time parameter changes are refused (the parameter services are open to "
                        "anyone on the domain); set parameters in the params file before the start (docs/security.md)")

# one byte per message kind, first in what is signed: a RobotState's tag cannot pass as a chirp's
STATE, CHIRP, DEPOSIT = b"S", b"C", b"D"
STEP, COMMAND = b"T", b"K"  # lockstep's channel: the world's Step, the robots' and the observer's StepCommand
COMMANDS = b"B"  # lockstep: a robot process's StepCommands, the COMMAND answers of its nodes in one sample
LINK = b"L"  # a /world/link request (free-running)


class SwarmKeyError(ValueError):
    """A key file that cannot be used (the message names the file, never its content)."""


class SwarmKey:
    """The shared secret and its HMAC. repr and str never show the secret."""

    def __init__(self, secret: bytes) -> None:
        if len(secret) < MIN_KEY_BYTES:
            raise SwarmKeyError(f"a swarm key needs at least {MIN_KEY_BYTES} bytes (got {len(secret)})")
        self._base = hmac.new(secret, digestmod=hashlib.sha256)  # keyed once; copy() per message is cheaper

    @classmethod
    def from_file(cls, path: str | Path) -> SwarmKey:
        """The file's bytes without surrounding whitespace (a line of text or raw random bytes)."""
        try:
            secret = Path(path).read_bytes().strip()
        except OSError as e:
            raise SwarmKeyError(f"swarm key file {path}: {e.strerror or e}") from None
        try:
            return cls(secret)
        except SwarmKeyError as e:
            raise SwarmKeyError(f"swarm key file {path}: {e}") from None

    def tag(self, kind: bytes, body: bytes) -> bytes:
        h = self._base.copy()
        h.update(kind)
        h.update(body)
        return h.digest()

    def verifies(self, kind: bytes, body: bytes, mac: bytes) -> bool:
        return len(mac) == MAC_BYTES and hmac.compare_digest(self.tag(kind, body), mac)

    def __repr__(self) -> str:
        return "SwarmKey(<secret>)"


@dataclass
class Freshness:
    """Replay rules in sim time: a message stamped more than `window` s away from now is refused; a
    RobotState must be newer than the last one accepted from its sender (the same stamp again is the
    filter overlap's second copy: ignored, not counted)."""
    window: float = 5.0
    limit: int = 4096  # senders remembered (every id is 32 bits: bounded so a spoofer cannot grow it)
    last_state: dict[int, float] = field(default_factory=dict)

    sender_lag: float = 2.0  # s: how far a chirp or deposit may be stamped before its sender's newest RobotState

    def check(self, stamp: float, now: float) -> str | None:
        if abs(now - stamp) > self.window:
            return "stamp outside the replay window"
        return None

    def from_sender(self, sender: int, stamp: float, now: float) -> str | None:
        """A chirp or deposit: inside the window, and not older than its sender's newest RobotState taken here
        by more than sender_lag. So a replay must be fresh for its sender, whether or not this receiver took
        the original (one that was out of range then has still heard the sender since, or it would not trust
        the chirp); sender_lag covers the reordering between topics of a loaded machine."""
        if reason := self.check(stamp, now):
            return reason
        last = self.last_state.get(sender)
        if last is not None and stamp < last - self.sender_lag:
            return "stale for its sender"
        return None

    def state(self, sender: int, stamp: float, now: float) -> str | None:
        """None: take it; "" : a duplicate (drop quietly); else why it is refused."""
        if reason := self.check(stamp, now):
            return reason
        last = self.last_state.get(sender)
        if last is not None and stamp <= last:
            return "" if stamp == last else "replayed or reordered RobotState"
        if last is None and len(self.last_state) >= self.limit:
            self.last_state = {i: t for i, t in self.last_state.items() if now - t <= self.window}
        self.last_state[sender] = stamp
        return None
