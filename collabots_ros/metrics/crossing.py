"""Whether a swarm crossed a gap or a slope by linking up, judged from one launcher run (--until-reached 3):
its result.json, its robots' logs and its standard output. Pure (used by bench/bench_assembly.py)."""
from __future__ import annotations

import math
import re

LINK_MADE = re.compile(r"link attach (\d+)-(\d+): ok")  # a robot log's line for a link made
LET_GO = "robots reached the target area"  # the launcher's stop line for --until-reached


def far_edge(scenario: dict) -> float:
    """The x (m) a robot must be beyond to have crossed: the largest far side over the scenario's difficult
    zones along x: a gap's centre x + width / 2 (gap.yaml 3.1, gap_two.yaml 5.0), a slope's crest, centre x +
    length / 2 (slope_group.yaml 3.5)."""
    zones = [z for z in (scenario.get("terrain") or {}).get("difficult_zones") or [] if z.get("axis", "x") == "x"]
    edges = [z["center"][0] + z["width"] / 2 for z in zones if z.get("kind") == "gap"]
    edges += [z["center"][0] + z["length"] / 2 for z in zones if z.get("kind") == "slope"]
    if not edges:
        raise ValueError("the scenario has no gap or slope zone along x")
    return max(edges)


def needed_across(count: int) -> int:
    """Robots that must end beyond the far edge: max(3, ceil(count / 2)), at most count."""
    return min(count, max(3, math.ceil(count / 2)))


def judge(result: dict | None, logs: str, edge: float, count: int, stdout: str = "") -> dict:
    """One launcher run (--until-reached 3), as the runtime tests judge it: links made (robot logs' "link
    attach A-B: ok"), robots whose final x is beyond `edge`, and whether the run stopped because 3 robots
    reached the target area holding no link (the launcher's stop line); crossed = a link made,
    needed_across(count) robots across and that stop. result None (no result.json): not crossed."""
    links = len(LINK_MADE.findall(logs))
    result = result or {}
    across = sorted((rid for rid, (x, _) in (result.get("final_positions") or {}).items() if x > edge),
                    key=lambda r: (len(str(r)), str(r)))
    let_go = LET_GO in stdout
    reached = result.get("sim_time") if let_go else None
    return {"links": links, "across": across, "first_on_target": result.get("first_on_target"), "reached": reached,
            "crossed": bool(links) and len(across) >= needed_across(count) and let_go}
