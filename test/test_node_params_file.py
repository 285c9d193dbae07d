"""A ROS 2 params file read for one node and checked against its ParamSpec table (node_params.load_params_file)."""
import subprocess
import sys
from pathlib import Path

import pytest

from collabots_ros.node_params import (
    ParameterError,
    ParamSpec,
    load_params_file,
    node_matches,
)

ROOT = Path(__file__).resolve().parent.parent
SPECS = [ParamSpec("robot_id", 0, 0, 1023, "id"), ParamSpec("comm_range", 1.5, 0.05, 100.0, "m"),
         ParamSpec("content_filter", True, None, None, "on"), ParamSpec("label", "x", None, None, "text")]


def write(tmp_path, text):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    return f


def test_sections_apply_by_node_name_in_file_order_and_overrides_win(tmp_path):
    f = write(tmp_path, "/**:\n  ros__parameters: {comm_range: 2, label: all}\n"
                        "/robot_3/robot:\n  ros__parameters: {comm_range: 3.0}\n"
                        "/**/robot:\n  ros__parameters: {content_filter: false}\n"
                        "world:\n  ros__parameters: {label: world}\n")
    r0 = load_params_file(f, "/robot_0/robot", SPECS)
    assert r0 == {"robot_id": 0, "comm_range": 2.0, "content_filter": False, "label": "all"}
    assert isinstance(r0["comm_range"], float)  # an integer is a valid double
    assert load_params_file(f, "/robot_3/robot", SPECS)["comm_range"] == 3.0
    assert load_params_file(f, "/world", SPECS)["label"] == "world"
    r = load_params_file(f, "/robot_3/robot", SPECS, ["comm_range:=0.5", "robot_id:=3"])
    assert (r["comm_range"], r["robot_id"]) == (0.5, 3)


def test_node_name_wildcards_as_rcl():
    assert node_matches("/**", "/robot_0/robot") and node_matches("/**", "/world")
    assert node_matches("/*/robot", "/robot_0/robot") and not node_matches("/*/robot", "/robot")
    assert node_matches("/**/robot", "/robot") and node_matches("robot", "/robot")
    assert not node_matches("/robot_1/robot", "/robot_10/robot")


@pytest.mark.parametrize("text, override, words", [
    ("/**:\n  ros__parameters: {comm_rang: 2.0}\n", None, ["p.yaml", "unknown parameter 'comm_rang'"]),
    ("/**:\n  ros__parameters: {comm_range: far}\n", None, ["p.yaml", "comm_range", "expected float"]),
    ("/**:\n  ros__parameters: {robot_id: 2000}\n", None, ["p.yaml", "robot_id", "out of range [0, 1023]"]),
    ("/**:\n  ros__parameters: {content_filter: 1}\n", None, ["content_filter", "expected bool"]),
    ("/**: [1, 2\n", None, ["p.yaml", "not YAML"]),
    ("/**: {comm_range: 2.0}\n", None, ["p.yaml", "no ros__parameters"]),
    ("/**:\n  ros__parameters: {}\n", "comm_range:=-1", ["-p comm_range:=-1", "out of range"]),
    ("/**:\n  ros__parameters: {}\n", "comm_range", ["NAME:=VALUE"]),
])
def test_bad_files_and_overrides_name_the_file_and_the_key(tmp_path, text, override, words):
    f = write(tmp_path, text)
    with pytest.raises(ParameterError) as e:
        load_params_file(f, "/robot_0/robot", SPECS, [override] if override else [])
    for w in words:
        assert w in str(e.value), str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot read"):
        load_params_file(tmp_path / "none.yaml", "/robot_0/robot", SPECS)


def test_config_robot_yaml_is_the_robot_table_defaults():
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    specs = ROBOT_PARAMS + BEHAVIOUR_PARAMS
    values = load_params_file(ROOT / "config" / "robot.yaml", "/robot_0/robot", specs)
    assert values == {s.name: s.default for s in specs}


def test_swarm_says_a_bad_robot_parameter_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "collabots_ros.swarm", "--robot-param", "comm_range:=-2",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=60,
                       check=False)
    err = [ln for ln in r.stderr.splitlines() if ln.strip() and "pybullet build time" not in ln]
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(err) == 1 and "comm_range" in err[0] and "out of range" in err[0], err
