#!/usr/bin/env python3
"""Write the parameter declarations' defaults into config/robot.yaml and config/world.yaml and their
table into docs/parameters.md (between the params markers). test/test_params_sync.py checks both are current.

    .venv/bin/python tools/sync_params.py
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from collabots_ros.cli.params import params_markdown  # noqa: E402
from collabots_ros.node_params import defaults_yaml  # noqa: E402
from collabots_ros.nodes.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS  # noqa: E402
from collabots_ros.nodes.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS  # noqa: E402

PER_ROBOT = {"robot_id"}  # given per robot on the command line, not in the shared file


def config_text(node: str, specs) -> str:
    body = defaults_yaml(node, [s for s in specs if s.name not in PER_ROBOT]).split("\n", 1)[1]
    return (f"# Defaults of every {node} node parameter (docs/parameters.md); written by "
            f"tools/sync_params.py from the declarations.\n/**:\n{body}")


def params_doc_text(doc: str) -> str:
    table = (params_markdown("robot", ROBOT_PARAMS + BEHAVIOUR_PARAMS) + "\n\n"
             + params_markdown("world", WORLD_NODE_PARAMS + PHYSICS_PARAMS))
    return re.sub(r"(<!-- params:begin -->\n).*?(<!-- params:end -->)", lambda m: m.group(1) + table + "\n" + m.group(2),
                  doc, flags=re.S)


def expected() -> dict[Path, str]:
    return {ROOT / "config" / "robot.yaml": config_text("robot", ROBOT_PARAMS + BEHAVIOUR_PARAMS),
            ROOT / "config" / "world.yaml": config_text("world", WORLD_NODE_PARAMS + PHYSICS_PARAMS),
            ROOT / "docs" / "parameters.md": params_doc_text((ROOT / "docs" / "parameters.md").read_text())}


if __name__ == "__main__":
    for path, text in expected().items():
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
