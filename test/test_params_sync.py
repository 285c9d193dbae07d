"""config/*.yaml and the README's parameter table say exactly what the nodes declare."""
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import sync_params  # noqa: E402


def test_config_and_readme_match_declarations():
    for path, text in sync_params.expected().items():
        assert path.read_text() == text, f"{path.name} is stale: run .venv/bin/python tools/sync_params.py"


def test_config_files_are_valid_ros_params_files():
    from collabots_ros.nodes.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    doc = yaml.safe_load((sync_params.ROOT / "config" / "robot.yaml").read_text())
    values = doc["/**"]["ros__parameters"]
    assert set(values) == {s.name for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS} - {"robot_id"}
    for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS:
        if s.name in values:
            assert values[s.name] == s.default, s.name
