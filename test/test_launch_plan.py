"""launch/swarm.launch.py without launch installed: its arguments are swarm's options (names, defaults, help),
it declares no default of its own, every node it would start exists and is given only parameters that node
declares, with values of their type and range; and started as the plan says (as launch would), a run is the same run as `swarm`'s."""
import ast
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from collabots_ros.param_spec import check_value

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILE = ROOT / "launch" / "swarm.launch.py"


def test_the_launch_file_takes_its_arguments_from_the_plan_only():
    tree = ast.parse(LAUNCH_FILE.read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "collabots_ros.launch_plan"
                for a in n.names}
    assert {"launch_arguments", "plan"} <= imported
    literal = [kw.arg for n in ast.walk(tree) if isinstance(n, ast.Call) for kw in n.keywords
               if kw.arg == "default_value" and isinstance(kw.value, ast.Constant)]
    assert not literal, "a default written in the launch file: it must come from swarm's parser"


def test_launch_arguments_are_swarms_options_with_its_defaults():
    from collabots_ros.launch_plan import FLAGS, OPTIONS, UDP_ONLY, launch_arguments
    from collabots_ros.launcher.command_line import build_parser
    actions = {a.option_strings[0]: a for a in build_parser()._actions if a.option_strings}
    args = {a.name: a for a in launch_arguments()}
    assert set(args) == set(OPTIONS) | {UDP_ONLY}
    for name, flag in OPTIONS.items():
        assert flag in actions, flag
        if name not in FLAGS:
            assert args[name].default == ("" if actions[flag].default is None else str(actions[flag].default)), name
        assert args[name].description == actions[flag].help
    assert args["markers"].default == "true" and args["free_running"].default == "false"


def _specs(cmd: list[str]) -> dict:
    from collabots_ros.behaviour.plugin import load_plugin, specs_of
    from collabots_ros.specs.markers import MARKERS_PARAMS
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
    exe = Path(cmd[0]).name if cmd[0] != sys.executable else cmd[2].rsplit(".", 1)[-1]
    specs = {"world": WORLD_NODE_PARAMS + PHYSICS_PARAMS, "markers": MARKERS_PARAMS,
             "robot": ROBOT_PARAMS + BEHAVIOUR_PARAMS + specs_of(load_plugin("paper"))}[exe]
    return {s.name: s for s in specs}


@pytest.mark.parametrize("values", [{}, {"robots": "20", "nodes_per_process": "5", "record": "x.mcap"},
                                    {"free_running": "true", "markers": "false", "udp_only": "false"},
                                    {"robots": "600", "scenario": "large", "nodes_per_process": "50"}],
                         ids=["defaults", "packed_recorded", "free_no_markers", "large_600"])
def test_every_process_of_the_plan_exists_with_declared_parameters(values, tmp_path):
    from collabots_ros.launch_plan import plan
    procs = plan(dict(values, out=str(tmp_path / "out")), 77)
    names = [p.name for p in procs]
    assert names[-1] == "measure" and "world" in names and ("markers" in names) == (values.get("markers") != "false")
    assert ("record" in names) == ("record" in values)
    robots = [p for p in procs if p.name.startswith("robot")]
    k = int(values.get("nodes_per_process", "1"))
    assert len(robots) == -(-int(values.get("robots", "12")) // k)
    for p in procs:
        assert os.access(p.cmd[0], os.X_OK), p.cmd[0]
        assert p.env["ROS_DOMAIN_ID"] == "77"
        if values.get("udp_only") != "false":
            assert Path(p.env["FASTDDS_DEFAULT_PROFILES_FILE"]).is_file()
        if "--ros-args" not in p.cmd:
            continue
        ros = p.cmd[p.cmd.index("--ros-args") + 1:]
        for flag, arg in zip(ros, ros[1:]):
            if flag == "--params-file":
                assert Path(arg).is_file(), arg
            if flag == "-p":  # declared, and a value the node takes (600 robots once gave the world 630.0 of
                name, value = arg.split(":=", 1)  # wait_for_robots, past its range: it exited at start-up)
                spec = _specs(p.cmd).get(name)
                assert spec is not None, (p.name, arg)
                check_value(spec, yaml.safe_load(value) if not isinstance(spec.default, str) else value, p.name)
    measure = procs[-1].cmd
    assert "--measure-only" in measure and "--record" not in measure


def test_started_as_planned_the_run_is_the_same_as_swarms(tmp_path, ros_env):
    """The plan's processes started by hand as launch would start them (world, markers, robots, then the
    measurement), in the test's domain: the measurement's result.json equals that of `swarm` run with the same
    values, field by field (lockstep)."""
    from runs import comparable, differences

    from collabots_ros.launch_plan import plan, swarm_argv
    from collabots_ros.processes import ProcessGroup
    values = {"robots": "4", "scenario": "small", "seed": "4", "duration": "8", "nodes_per_process": "2"}
    domain = int(ros_env["ROS_DOMAIN_ID"])
    launched = tmp_path / "launched"
    group = ProcessGroup(log_dir=launched / "logs")
    try:
        for p in plan(dict(values, out=str(launched)), domain):
            child = group.start(p.name, p.cmd, env=p.env)
            time.sleep(0.15)
        assert child.proc.wait(timeout=240) == 0, child.log_tail(30)  # the measurement ends the run
    finally:
        group.stop_all()
    assert not group.alive()
    direct = tmp_path / "direct"
    r = subprocess.run([sys.executable, "-m", "collabots_ros.swarm", *swarm_argv(dict(values, out=str(direct))),
                        "--domain-id", str(domain), "--quiet"], env=ros_env, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    a, b = comparable(launched / "result.json"), comparable(direct / "result.json")
    assert a["sim_time"] >= 7.5 and not a["died"], a
    assert not differences(a, b), differences(a, b)
