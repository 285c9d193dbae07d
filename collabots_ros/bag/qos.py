"""QoS profiles as rosbag2 stores them: `offered_qos_profiles`, a YAML list (bag metadata version 9).

Each profile is a dict with rosbag2's keys and rmw's lower-case policy names ("keep_last", "reliable",
"transient_local", "automatic", ...); durations are {sec, nsec}; infinite is {9223372036, 854775807}.
The text is emitted in yaml-cpp's block style, the way rosbag2 dumps it. No rclpy import.
"""
from __future__ import annotations

from typing import Any

import yaml

from collabots_ros.bag import BagError

INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
        "liveliness_lease_duration", "avoid_ros_namespace_conventions")
DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
POLICIES = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
                   "best_available"),
}  # index = the rmw enum value, used by version <= 8 bags that stored integers


def default_profile() -> dict[str, Any]:
    """rosbag2's default offer: keep_last 10, reliable, volatile, everything else unspecified."""
    zero = {"sec": 0, "nsec": 0}
    return {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
            "deadline": dict(zero), "lifespan": dict(zero), "liveliness": "system_default",
            "liveliness_lease_duration": dict(zero), "avoid_ros_namespace_conventions": False}


def duration_from_ns(ns: int) -> dict[str, int]:
    """rmw_time_t from nanoseconds (rclpy reports infinite as 2**63 - 1 ns)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def dump_profiles(profiles: list[dict[str, Any]]) -> str:
    """The offered_qos_profiles text: yaml-cpp block style, keys in rosbag2's order."""
    lines: list[str] = []
    for p in profiles:
        for i, key in enumerate(KEYS):
            lead = "- " if i == 0 else "  "
            value = p[key]
            if key in DURATIONS:
                lines.append(f"{lead}{key}:")
                lines.append(f"    sec: {int(value['sec'])}")
                lines.append(f"    nsec: {int(value['nsec'])}")
            elif isinstance(value, bool):
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return "\n".join(lines) if lines else "[]"


# libyaml's safe loader where PyYAML was built with it (the wheel is): the same documents, about 10x
# faster, which is most of what opening a bag of many topics costs
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def parse_profiles(text: str) -> list[dict[str, Any]]:
    """Read offered_qos_profiles (version 9 names or version <= 8 integers) into version 9 dicts."""
    if not text.strip():
        return []
    try:
        data = yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        raise BagError(f"offered_qos_profiles is not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, list):
        raise BagError("offered_qos_profiles must be a YAML list of profiles")
    out = []
    for entry in data:
        if not isinstance(entry, dict):
            raise BagError("offered_qos_profiles: each profile must be a mapping")
        p = default_profile()
        for key in KEYS:
            if key not in entry:
                continue
            value = entry[key]
            if key in POLICIES:
                names = POLICIES[key]
                if isinstance(value, int) and not isinstance(value, bool):
                    value = names[value] if 0 <= value < len(names) else "unknown"
                value = str(value).lower()
                if value not in names:
                    raise BagError(f"offered_qos_profiles: unknown {key} policy {value!r}")
            elif key in DURATIONS:
                value = {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
            elif key == "depth":
                value = int(value)
            else:
                value = bool(value)
            p[key] = value
        out.append(p)
    return out


def adapt_offer(profiles: list[dict[str, Any]], depth: int = 10) -> dict[str, Any]:
    """rosbag2's adapt_offer_to_recorded_offers: the recorded offer with keep_last history (discovery
    reports history 'unknown', depth 0) if all agree on the policies that decide compatibility
    (history and lifespan excluded), else rosbag2's default offer."""
    if not profiles:
        out = default_profile()
    else:
        ref = profiles[0]
        same = all(all(p[k] == ref[k] for k in ("reliability", "durability", "deadline", "liveliness",
                                                    "liveliness_lease_duration")) for p in profiles)
        out = dict(ref) if same else default_profile()
    out["history"], out["depth"] = "keep_last", depth
    return out


def adapt_request(profiles: list[dict[str, Any]], depth: int) -> dict[str, Any]:
    """rosbag2's adapt_request_to_offers: reliable only if every publisher is, transient_local only if
    every publisher is, so that the subscription matches them all."""
    p = default_profile()
    p["depth"] = depth
    if profiles:
        p["reliability"] = ("reliable" if all(q["reliability"] == "reliable" for q in profiles)
                            else "best_effort")
        p["durability"] = ("transient_local" if all(q["durability"] == "transient_local" for q in profiles)
                           else "volatile")
    return p
