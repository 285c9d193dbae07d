"""`collabots params [robot|world]`: every node parameter as a Markdown table (the README's tables)."""
from __future__ import annotations

from collabots_ros.arguments import VerbParser

HELP = "the node parameter tables (name, default, range, meaning) in Markdown"
NODES = ("robot", "world")


def tables() -> dict[str, list]:
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
    return {"robot": ROBOT_PARAMS + BEHAVIOUR_PARAMS, "world": WORLD_NODE_PARAMS + PHYSICS_PARAMS}


def params_markdown(node: str, specs) -> str:
    lines = [f"| {node} parameter | default | range | meaning |", "|---|---|---|---|"]
    for s in specs:
        rng = "" if s.lo is None else f"{s.lo} .. {s.hi}"
        d = ("true" if s.default else "false") if isinstance(s.default, bool) else s.default
        lines.append(f"| `{s.name}` | {d} | {rng} | {s.description} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    ap = VerbParser(prog="collabots params", description=HELP)
    ap.add_argument("node", nargs="*", help="robot, world (default: both)")
    a = ap.parse_args(argv)
    for w in a.node:  # not argparse's choices: with nargs="*" it rejects the empty default
        if w not in NODES:
            ap.error(f"unknown node '{w}' ({', '.join(NODES)})")
    t = tables()
    for w in a.node or NODES:
        print(params_markdown(w, t[w]))
    return 0
