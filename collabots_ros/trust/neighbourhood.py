"""Who a robot hears: the DDS content-filter box on sender position, the exact comm_range check, and the
validation of what neighbours send. Pure Python: the robot node turns messages into these calls.

Two stages, both needed:
1. the content filter (evaluated by Fast DDS, possibly on the writer side) admits senders inside an
   axis-aligned box of half-size comm_range + margin around where the box was last centred; the box is
   re-centred only when the robot has moved more than margin from that centre, so a sender within
   comm_range of the robot is always inside the box and the filter is not re-set every tick;
2. the exact Euclidean distance check drops the box's corners (counted as out_of_range).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

# Plain fields of RobotState / Chirp / PheromoneDeposit the filter reads (sender position).
FILTER_EXPRESSION = "x > %0 AND x < %1 AND y > %2 AND y < %3"


@dataclass
class FilterBox:
    comm_range: float
    margin: float
    cx: float = math.nan
    cy: float = math.nan
    updates: int = 0

    def __post_init__(self) -> None:
        self._check(self.comm_range, self.margin)

    @staticmethod
    def _check(comm_range: float, margin: float) -> None:
        if not (comm_range > 0 and math.isfinite(comm_range)):
            raise ValueError(f"comm_range must be a positive finite number (got {comm_range})")
        if not (margin > 0 and math.isfinite(margin)):
            raise ValueError(f"filter_margin must be a positive finite number (got {margin})")

    def resize(self, comm_range: float, margin: float) -> None:
        """New sizes (ValueError if invalid); the next position re-centres the box, i.e. re-subscribes."""
        self._check(comm_range, margin)
        self.comm_range, self.margin = comm_range, margin
        self.cx = self.cy = math.nan

    @property
    def half(self) -> float:
        return self.comm_range + self.margin

    def needs_update(self, x: float, y: float) -> bool:
        """True when the robot left the part of the box in which its comm disc is still covered."""
        if math.isnan(self.cx):
            return True
        return max(abs(x - self.cx), abs(y - self.cy)) > self.margin

    def recentre(self, x: float, y: float) -> list[str]:
        """Centre the box on (x, y); returns the filter's expression parameters (DDS wants strings)."""
        self.cx, self.cy = x, y
        self.updates += 1
        return self.parameters()

    def parameters(self) -> list[str]:
        h = self.half
        return [f"{self.cx - h:.6f}", f"{self.cx + h:.6f}", f"{self.cy - h:.6f}", f"{self.cy + h:.6f}"]

    def contains(self, x: float, y: float) -> bool:
        h = self.half
        return abs(x - self.cx) < h and abs(y - self.cy) < h


@dataclass(frozen=True)
class Limits:
    """What a plausible neighbour message looks like; anything else is rejected and counted."""
    max_robot_id: int = 1023
    position_limit: float = 1000.0   # |x|, |y| in metres
    speed_limit: float = 10.0        # m/s
    omega_limit: float = 50.0        # rad/s
    fitness_limit: float = 1e6
    max_path_len: int = 1024         # PheromoneDeposit's bound on path and edges (msg_defs)
    max_deposit_id: int = 32         # PheromoneDeposit's bound on deposit_id


def finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def check_state(robot_id: int, x: float, y: float, vx: float, vy: float, omega: float, fitness: float,
                best_x: float, best_y: float, best_fitness: float, lim: Limits) -> str | None:
    """Why a RobotState is invalid, or None. NaN is allowed only where the message says 'NaN if none'."""
    if robot_id > lim.max_robot_id:
        return f"unknown robot id {robot_id}"
    if not finite(x, y, vx, vy, omega, fitness):
        return "non-finite value"
    best = (best_x, best_y, best_fitness)
    if any(math.isinf(v) for v in best) or (any(map(math.isnan, best)) and not all(map(math.isnan, best))):
        return "bad personal best (NaN is allowed only for all three fields: no best yet)"
    if all(map(math.isnan, best)):
        best_x = best_y = best_fitness = 0.0
    if abs(x) > lim.position_limit or abs(y) > lim.position_limit:
        return f"absurd position ({x:.3g}, {y:.3g})"
    if abs(best_x) > lim.position_limit or abs(best_y) > lim.position_limit:
        return "absurd best position"
    if math.hypot(vx, vy) > lim.speed_limit or abs(omega) > lim.omega_limit:
        return "absurd velocity"
    if abs(fitness) > lim.fitness_limit or abs(best_fitness) > lim.fitness_limit:
        return "absurd fitness"
    return None


CHIRP_KINDS = (0, 1, 2, 3)  # Chirp.COME_HITHER, TARGET_FOUND, ASSEMBLE, ASSEMBLE_HINGED


def check_chirp(sender: int, origin: int, x: float, y: float, tx: float, ty: float, radius: float,
                strength: float, lim: Limits, kind: int = 0, hops: int = 0) -> str | None:
    """Why a chirp is invalid on its own, or None (what needs the heard RobotStates: trust.plausibility)."""
    if sender > lim.max_robot_id or origin > lim.max_robot_id:
        return "unknown robot id"
    if kind not in CHIRP_KINDS:
        return "unknown chirp kind"
    if hops == 0 and origin != sender:
        return "hops-0 chirp not from its origin"
    if not finite(x, y, tx, ty, radius, strength):
        return "non-finite value"
    if max(abs(x), abs(y), abs(tx), abs(ty)) > lim.position_limit:
        return "absurd position"
    if not 0.0 <= radius <= lim.position_limit:
        return "absurd target radius"
    if not 0.0 <= strength <= 1.0:
        return "strength outside [0, 1]"
    return None


def check_deposit(sender: int, x: float, y: float, edge_from: list[int], edge_to: list[int],
                  amounts: list[float], n_places: int, lim: Limits, deposit_id: str = "") -> str | None:
    if sender > lim.max_robot_id:
        return "unknown robot id"
    if not finite(x, y) or max(abs(x), abs(y)) > lim.position_limit:
        return "bad sender position"
    if not (len(edge_from) == len(edge_to) == len(amounts)):
        return "edge and amount lists differ in length"
    if len(amounts) > lim.max_path_len:
        return "path too long"
    if len(deposit_id) > lim.max_deposit_id:
        return "deposit id too long"
    if not _deposit_id_ok(deposit_id, sender):
        return "malformed deposit id (not <origin id>:<seq>)"
    if any(not math.isfinite(a) or a < 0 or a > 1.0 for a in amounts):
        return "amount not in [0, 1]"
    if any(i >= n_places or j >= n_places for i, j in zip(edge_from, edge_to)):
        return "unknown place"
    return None


def _deposit_id_ok(deposit_id: str, sender: int) -> bool:
    """"<origin>:<seq>", both decimal, origin a robot id, seq a uint32 (the id is the deposit's origin, which a
    relay keeps; only its form can be checked)."""
    origin, sep, seq = deposit_id.partition(":")
    return (bool(sep) and origin.isascii() and origin.isdigit() and seq.isascii() and seq.isdigit()
            and int(seq) <= 0xFFFFFFFF and int(origin) <= 0xFFFFFFFF)


@dataclass
class SeenChirps:
    """Chirps already taken: while the filter box moves, one can arrive through the old and the new
    subscription (collabots_ros.nodes.filtered)."""
    keep: float = 10.0  # s a chirp is remembered once the log is full
    limit: int = 512  # chirps remembered before the older than `keep` are forgotten
    seen: dict[tuple, float] = field(default_factory=dict)

    def first(self, key: tuple, now: float) -> bool:
        if key in self.seen:
            return False
        self.seen[key] = now
        if len(self.seen) > self.limit:
            self.seen = {k: t for k, t in self.seen.items() if now - t < self.keep}
        return True


def drop_stale(neighbours: dict, now: float, max_age: float) -> None:
    """Forget neighbours (anything with a .stamp) not heard for max_age."""
    for i in [i for i, n in neighbours.items() if now - n.stamp > max_age]:
        del neighbours[i]


@dataclass
class Neighbourhood:
    """Counts and the set of senders heard within comm_range."""
    robot_id: int
    comm_range: float
    delivered: int = 0
    out_of_range: int = 0
    rejected: int = 0
    heard: set[int] = field(default_factory=set)
    last_heard: dict[int, float] = field(default_factory=dict)
    reject_reasons: dict[str, int] = field(default_factory=dict)

    def reject(self, reason: str) -> None:
        self.rejected += 1
        self.reject_reasons[reason] = self.reject_reasons.get(reason, 0) + 1

    def in_range(self, sender: int, x: float, y: float, own_x: float, own_y: float, now: float,
                 hear: bool = True) -> bool:
        """The exact distance check; counts the outcome. Own echoes are neither counted nor kept.
        hear: the sender joins `heard` (a RobotState; a chirp alone names a sender it may not be)."""
        if sender == self.robot_id:
            return False
        if math.hypot(x - own_x, y - own_y) > self.comm_range:
            self.out_of_range += 1
            return False
        self.delivered += 1
        if hear:
            self.heard.add(sender)
            self.last_heard[sender] = now
        return True

    def outside(self, n: int = 1) -> None:
        """n senders dropped before deserialisation (outside the filter box, so beyond comm_range)."""
        self.out_of_range += n

    def recent(self, now: float, window: float = 1.0) -> int:
        return sum(1 for t in self.last_heard.values() if now - t <= window)
