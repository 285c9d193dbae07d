"""Which topics to record or replay, and under which names (remapping). No rclpy import.

Patterns are exact names or shell-style globs ("/robot_*/odom"); a remap rule FROM:=TO renames the
topic FROM, or, when FROM is a namespace, every topic under it (/robot_3:=/replay/robot_3 turns
/robot_3/odom into /replay/robot_3/odom).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fnmatch import fnmatchcase

from collabots_ros.bag import BagError

# The swarm's topics (recorded by default): see docs/recording.md
SWARM_TOPICS = ("/clock", "/swarm/*", "/world/status", "/world/ground_truth", "/robot_*/odom", "/robot_*/cmd_vel",
                "/robot_*/status", "/robot_*/proximity", "/robot_*/light", "/robot_*/ground")


def _check_name(name: str, what: str) -> None:
    if not name.startswith("/") or "//" in name or (len(name) > 1 and name.endswith("/")):
        raise BagError(f"{what} {name!r} must be an absolute topic name like /robot_1/odom")


@dataclass
class TopicFilter:
    """include: patterns a topic must match (empty = every topic); exclude: patterns it must not."""
    include: tuple[str, ...] = SWARM_TOPICS
    exclude: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for p in (*self.include, *self.exclude):
            _check_name(p, "topic pattern")

    def matches(self, topic: str) -> bool:
        if any(fnmatchcase(topic, p) for p in self.exclude):
            return False
        return not self.include or any(fnmatchcase(topic, p) for p in self.include)


@dataclass
class Remap:
    """Ordered FROM:=TO rules; the first that applies wins."""
    rules: list[tuple[str, str]] = field(default_factory=list)

    @classmethod
    def parse(cls, texts: list[str]) -> "Remap":
        rules = []
        for text in texts:
            src, sep, dst = text.partition(":=")
            if not sep:
                raise BagError(f"remap {text!r} must be FROM:=TO")
            _check_name(src, "remap source")
            _check_name(dst, "remap target")
            rules.append((src, dst))
        return cls(rules)

    def apply(self, topic: str) -> str:
        for src, dst in self.rules:
            if topic == src:
                return dst
            prefix = src.rstrip("/") + "/"
            if topic.startswith(prefix):
                return dst.rstrip("/") + "/" + topic[len(prefix):]
        return topic
