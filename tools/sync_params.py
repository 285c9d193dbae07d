#!/usr/bin/env python3
"""Write the parameter tables' defaults (collabots_ros/specs/) into config/robot.yaml, config/world.yaml and
config/markers.yaml, and the robot, world and launcher tables into docs/parameters.md (between the params markers).
test/test_params_sync.py checks they are current.

    .venv/bin/python tools/sync_params.py
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from collabots_ros.cli.params import params_markdown  # noqa: E402
from collabots_ros.param_spec import defaults_yaml  # noqa: E402
from collabots_ros.specs.launcher import LAUNCHER_PARAMS  # noqa: E402
from collabots_ros.specs.markers import MARKERS_PARAMS  # noqa: E402
from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS  # noqa: E402
from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS  # noqa: E402

PER_ROBOT = {"robot_id"}  # given per robot on the command line, not in the shared file


def config_text(node: str, specs, doc: str = "docs/parameters.md") -> str:
    body = defaults_yaml(node, [s for s in specs if s.name not in PER_ROBOT]).split("\n", 1)[1]
    return (f"# Defaults of every {node} node parameter ({doc}); written by "
            f"tools/sync_params.py from the declarations.\n/**:\n{body}")


def params_doc_text(doc: str) -> str:
    table = (params_markdown("robot", ROBOT_PARAMS + BEHAVIOUR_PARAMS) + "\n\n"
             + params_markdown("world", WORLD_NODE_PARAMS + PHYSICS_PARAMS) + "\n\n"
             + params_markdown("launcher", LAUNCHER_PARAMS))
    return re.sub(r"(<!-- params:begin -->\n).*?(<!-- params:end -->)", lambda m: m.group(1) + table + "\n" + m.group(2),
                  doc, flags=re.S)


def expected() -> dict[Path, str]:
    return {ROOT / "config" / "robot.yaml": config_text("robot", ROBOT_PARAMS + BEHAVIOUR_PARAMS),
            ROOT / "config" / "world.yaml": config_text("world", WORLD_NODE_PARAMS + PHYSICS_PARAMS),
            ROOT / "config" / "markers.yaml": config_text("markers", MARKERS_PARAMS, "docs/visualisation.md"),
            ROOT / "docs" / "parameters.md": params_doc_text((ROOT / "docs" / "parameters.md").read_text())}


if __name__ == "__main__":
    for path, text in expected().items():
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
