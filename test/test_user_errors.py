"""A user mistake gets one clear line on stderr and a non-zero exit, never a traceback."""
import subprocess
import sys

import pytest


def run(args, env=None, timeout=60):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout, env=env)


def one_line_error(r, code, *words):
    err = [ln for ln in r.stderr.splitlines() if ln.strip() and "pybullet build time" not in ln]
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


def test_swarm_unknown_scenario():
    one_line_error(run(["collabots_ros.swarm", "--scenario", "nowhere"]), 2, "scenario 'nowhere' not found", "default")


def test_swarm_bad_option_values():
    one_line_error(run(["collabots_ros.swarm", "--robots", "-3"]), 2, "--robots")
    one_line_error(run(["collabots_ros.swarm", "--kill", "three"]), 2, "--kill")
    # a pattern the recorder would refuse: said before any process starts (it once started the run, then the recorder died)
    one_line_error(run(["collabots_ros.swarm", "--record", "x.mcap", "--record-exclude", "swarm"]), 2, "--record-exclude",
                   "'swarm'")


def test_swarm_scenario_with_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\narena: {width: 4, height: 4}\ntargets:\n  - {center: [1, 1], radius: -1}\n"
                   "robots: {count: 2, start: {center: [2, 2], radius: 1}}\nwheels: 3\n")
    one_line_error(run(["collabots_ros.swarm", "--scenario", str(bad)]), 2, "bad.yaml")


@pytest.mark.parametrize("param, word", [("comm_range:=-1.0", "comm_range"), ("control_rate:=fast", "control_rate"),
                                         ("max_speed:=-0.1", "max_speed")])
def test_robot_invalid_parameter(ros_env, param, word):
    r = run(["collabots_ros.nodes.robot", "--ros-args", "-p", param], env=ros_env)
    one_line_error(r, 2, word)


def test_world_invalid_scenario(ros_env, tmp_path):
    bad = tmp_path / "w.yaml"
    bad.write_text("name: w\narena: {width: 4, height: 4}\ntargets: []\nrobots: {count: 2, start: {center: [2, 2], radius: 1}}\n")
    r = run(["collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={bad}"], env=ros_env)
    one_line_error(r, 2, "targets")


def test_physics_backend_refusals_are_one_line(ros_env):
    one_line_error(run(["collabots_ros.swarm", "--physics", "kinematic", "--scenario", "gap"]), 2,
                   "difficult zones (gap)", "pybullet")
    one_line_error(run(["collabots_ros.swarm", "--physics", "ode"]), 2, "--physics")
    r = run(["collabots_ros.nodes.world", "--ros-args", "-p", "physics:=ode"], env=ros_env)
    one_line_error(r, 2, "unknown backend 'ode'")
    r = run(["collabots_ros.nodes.world", "--ros-args", "-p", "physics:=kinematic", "-p", "scenario:=slope"], env=ros_env)
    one_line_error(r, 2, "difficult zones (slope)")


def test_bag_info_on_corrupt_file(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"\x89MCAP0\r\n" + b"\x00garbage" * 20)
    r = run(["collabots_ros.cli", "bag", "info", str(f)])
    assert r.returncode != 0 and "Traceback" not in r.stderr and r.stderr.strip(), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_launch_file_compiles():
    import py_compile
    from pathlib import Path
    py_compile.compile(str(Path(__file__).resolve().parent.parent / "launch" / "swarm.launch.py"), doraise=True)


def test_swarm_option_values_that_once_gave_tracebacks(tmp_path):
    """Each of these printed a Python traceback (issue 30): now one line naming the value, exit 2."""
    afile = tmp_path / "a_file"
    afile.write_text("x")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    one_line_error(run(["collabots_ros.swarm", "--domain-id", "0"]), 2, "--domain-id")
    one_line_error(run(["collabots_ros.swarm", "--stagger", "-1"]), 2, "--stagger")
    one_line_error(run(["collabots_ros.swarm", "--out", str(afile)]), 2, "--out", "not a directory")
    one_line_error(run(["collabots_ros.swarm", "--scenario", str(binary)]), 2, "not UTF-8")
    one_line_error(run(["collabots_ros.swarm", "--params-file", str(binary), "--out", str(tmp_path / "o")]), 2,
                   "not UTF-8")
    one_line_error(run(["collabots_ros.swarm", "--robots", "200"]), 2, "cannot place 200 robots")


@pytest.mark.parametrize("node", ["robot", "world"])
def test_a_params_file_that_is_not_yaml_is_one_line_and_exit_2(ros_env, tmp_path, node):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    r = run([f"collabots_ros.nodes.{node}", "--ros-args", "--params-file", str(binary)], env=ros_env)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    # rcl logs its own line first; ours names the file
    ours = [ln for ln in r.stderr.splitlines() if ln.startswith(f"{node}: ")]
    assert len(ours) == 1 and "Couldn't parse params file" in ours[0], r.stderr
