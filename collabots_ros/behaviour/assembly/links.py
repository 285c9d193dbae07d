"""The links a chain member holds: made on the world's answer, or seen in a neighbour's advertised
`links` (it docked onto me); dropped when the other side releases or goes silent for `link_ttl`.

The world (World.attach/detach, the /world/link service) makes the physical joint; this is what the
robot knows of it, and the requests it sends (at most one per `link_retry` for the same robot and kind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from collabots_ros.behaviour.perception import Neighbour


@dataclass
class LinkBook:
    robot_id: int
    links: set[int] = field(default_factory=set)
    requests: list[tuple[int, bool]] = field(default_factory=list)  # (other_id, attach) to send this tick
    heard: dict[int, float] = field(default_factory=dict)  # sim time a linked robot was last heard (inf: not yet)
    seen: set[int] = field(default_factory=set)  # robots whose RobotState listed me (their side of the link)
    requested: dict[tuple[int, bool], float] = field(default_factory=dict)

    def result(self, other: int, attach: bool, ok: bool) -> bool:
        """The world's answer to a request; True when a link was made."""
        if attach and ok:
            self.links.add(other)
            self.heard[other] = math.inf  # fresh until the neighbour has been heard once
            return True
        if not attach:
            self.links.discard(other)  # released, or there was no link to release
        return False

    def sync(self, t: float, peers: dict[int, Neighbour], link_ttl: float) -> None:
        """Links made or released by the other side, and links to robots that went silent."""
        me = self.robot_id
        for rid, n in peers.items():
            theirs = set(getattr(n, "links", ()))
            if me in theirs and rid not in self.links and rid not in self.seen:
                self.links.add(rid)  # it docked onto me
            if rid in self.links:
                self.heard[rid] = t
                if me not in theirs and rid in self.seen:
                    self.links.discard(rid)  # it released me (after having listed me once)
            if me in theirs:
                self.seen.add(rid)
            else:
                self.seen.discard(rid)
        for rid in list(self.links):
            last = self.heard.get(rid, t)
            if rid not in peers and math.isfinite(last) and t - last > link_ttl:
                self.links.discard(rid)  # gone (removed or out of range): free to go on
                self.requests.append((rid, False))
            elif rid not in peers and not math.isfinite(last):
                self.heard[rid] = t

    def request(self, t: float, other: int, attach: bool, retry: float) -> None:
        key = (int(other), bool(attach))
        if t - self.requested.get(key, -math.inf) >= retry:
            self.requested[key] = t
            self.requests.append(key)

    def component(self, peers: dict[int, Neighbour]) -> set[int]:
        """Ids linked to me directly or through heard neighbours' advertised links (me included)."""
        seen, todo = {self.robot_id}, list(self.links)
        while todo:
            r = todo.pop()
            if r in seen:
                continue
            seen.add(r)
            n = peers.get(r)
            if n is not None:
                todo.extend(x for x in getattr(n, "links", ()) if x not in seen)
        return seen
