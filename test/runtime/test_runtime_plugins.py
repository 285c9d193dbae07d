"""The controller plug-ins over real processes (docs/behaviours.md): `swarm --controller NAME`, 12 robots
six to a process, the world in pybullet, lockstep. Each shipped example reaches its metric's documented
threshold; in lockstep a seed gives one run, so each asserts the value its seed gives (within SLACK, for
another CPU's floating point). A plug-in that fails stops its robot only, and the run reports it; one
that is not there is one line and exit 2 before anything starts."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(300)

# name, scenario, sim s, the value seed 1 gives. Shorter than docs/behaviours.md's runs (30-40 sim s, seeds 1-3,
# bench/bench_plugins.py), long enough for each threshold: a run's value depends on its length (a mean over its
# last 5 s), except majority's, its time to consensus (which held to 40 s).
EXAMPLES = [("dispersion", "open", 20, 1.074), ("aggregation", "scatter", 30, 1.0), ("flocking", "open", 20, 0.937),
            ("random_walk", "open", 30, 0.438), ("majority", "two_targets", 25, 17.8)]
SLACK = {"nearest_neighbour": 0.03, "largest_cluster": 0.09, "polarisation": 0.03, "coverage": 0.02, "decision": 1.0}


def swarm(out: Path, ros_env: dict, *args: str, timeout: float = 240) -> tuple[subprocess.CompletedProcess, dict]:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--robots", "12", "--nodes-per-process", "6", "--no-markers",
           "--seed", "1", "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "10", *args]
    r = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=timeout)
    res = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    return r, res


@pytest.mark.parametrize("name, scenario, duration, value", EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_an_example_reaches_its_threshold_over_processes(tmp_path, ros_env, name, scenario, duration, value):
    r, res = swarm(tmp_path, ros_env, "--controller", name, "--scenario", scenario, "--duration", str(duration))
    assert r.returncode == 0 and not res["died"] and not res["controller_errors"], r.stdout[-2000:] + r.stderr[-2000:]
    pat = res["pattern"]
    print(f"{name}: {pat['line']}, wall {res['wall_time']:.0f} s")
    assert pat["reached"], pat
    assert abs(pat["value"] - value) <= SLACK[pat["metric"]], pat
    assert res["controller"] == name and Path(res["pattern_png"]).stat().st_size > 10_000
    assert f"{name}: {pat['line']}" in r.stdout  # printed at the end


BROKEN = Path(__file__).resolve().parents[1] / "data" / "broken_plugin.py"  # fails on purpose


def test_a_failing_plugin_stops_its_robot_and_the_run_reports_it(tmp_path, ros_env):
    spec = f"{BROKEN}:Broken"
    r, res = swarm(tmp_path / "run", ros_env, "--controller", spec, "--scenario", "open", "--duration", "12")
    assert r.returncode == 1 and not res["died"] and not res["wedged"], r.stdout[-2000:]  # reported, exit 1
    errors = res["controller_errors"]
    assert len(errors) == 2, errors
    assert errors[0].startswith(f"controller {spec} failed on robot 3 at sim 2.") and "RuntimeError: boom" in errors[0]
    assert "on robot 5" in errors[1] and "Action.v is nan; robot stopped" in errors[1]
    assert all(f"failed: {e}" in r.stdout for e in errors)
    assert res["pattern"]["value"] > 0.6  # the other ten dispersed all the same


def test_a_plugin_not_found_is_one_line_and_exit_2_before_anything_starts(tmp_path, ros_env):
    r, res = swarm(tmp_path, ros_env, "--controller", "mypkg.flocking:Flocking", timeout=60)
    assert r.returncode == 2 and r.stderr.strip() == "swarm: controller 'mypkg.flocking:Flocking': module 'mypkg' not found"
    assert not list(tmp_path.glob("logs/*.log")) and not (tmp_path / "pids.json").exists() and not res
    robot = [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args", "-p", "controller:=nope"]
    r = subprocess.run(robot, env=ros_env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.strip().startswith("robot: invalid parameter: controller 'nope': no such plug-in")


def test_a_plugins_parameters_are_robot_parameters(ros_env):
    from rclpy.parameter import Parameter

    from ros_probe import robot_node
    with robot_node(ros_env, "controller:=majority", "majority_speed:=0.12") as node:
        assert node.get_parameter("majority_speed").value == 0.12 and node.plugin.robot.params.speed == 0.12
        assert node.set_parameters([Parameter("majority_dissemination", value=20.0)])[0].successful
        assert node.plugin.robot.params.dissemination == 20.0  # read by the plug-in from the next period on
        assert not node.set_parameters([Parameter("majority_a_x", value=2.0)])[0].successful  # fixed at start-up
