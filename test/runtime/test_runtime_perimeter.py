"""The paper's headline behaviour over real processes: 8 robots + the pybullet world (once the kinematic one)
search, a finder's ground sensor finds the target area, the call spreads by relayed chirps only, and the perimeter forms
(Delta >= 0.8), with four robot nodes per process; the fault run, one robot per process, kills 2 of the 8
during the search and the other 6 still form it. In lockstep (docs/lockstep.md) a seed gives one run
whatever the machine does, so each test runs one seed and asserts what it gives: the perimeter, and its
time within SLACK (the bound allows for another CPU's floating point, not for chance).
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "perimeter8.yaml"
BOUND = 120.0  # sim s
SLACK = 2.0  # sim s around the formation time each seed gives
KINEMATIC_FORMED_AT = 52.8  # sim s, seed 1 with --physics kinematic (56.4 with pybullet)
pytestmark = pytest.mark.timeout(600)


def run_swarm(out: Path, seed: int, ros_env: dict, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", str(seed),
           "--duration", str(BOUND), "--until-formed", "--out", str(out),
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "10", "--no-plots", *extra]
    r = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=600)
    (out / "stdout.txt").write_text(r.stdout + r.stderr)
    res = json.loads((out / "result.json").read_text())
    res["returncode"] = r.returncode
    res["stdout"] = r.stdout
    return res


def check_relay_only(r: dict) -> None:
    assert r["returncode"] == 0 and not r["died"], r["stdout"][-3000:]
    assert r["first_on_target"] is not None, "no robot's ground sensor found the target area"
    for rid, how in r["learned"].items():
        # knowledge comes from the ground sensor or from an informed robot within comm_range, never
        # from further away: the chirp reaches only neighbours and spreads by relay
        assert how["by_itself"] or how["in_range"], f"robot {rid} learned the target out of range: {how}"


def test_perimeter_forms_and_the_call_spreads_by_relay_only(tmp_path, ros_env):
    r = run_swarm(tmp_path / "seed1", 1, ros_env, "--nodes-per-process", "4")
    check_relay_only(r)
    print(f"seed 1: formed at {r['formed_at']}, first on the target area at {r['first_on_target']}, "
          f"wall {r['wall_time']:.0f} s")
    assert r["formed"] and r["final_delta"] >= 0.8, r["stdout"][-3000:]
    assert abs(r["formed_at"] - 56.4) <= SLACK and abs(r["first_on_target"] - 27.8) <= SLACK, r
    # --no-plots: no picture, and result.json says so
    assert r["plot_png"] is r["arena_png"] is r["pheromone_png"] is None and not list((tmp_path / "seed1").glob("*.png"))


def test_killing_2_of_8_still_ends_in_a_perimeter_of_the_rest(tmp_path, ros_env):
    r = run_swarm(tmp_path / "fault", 2, ros_env, "--kill", "2@12", "--kill", "5@12", "--nodes-per-process", "1")
    assert "killing robot 2 (robot_2) at sim 12.0 s" in r["stdout"] and "killing robot 5" in r["stdout"], \
        r["stdout"][-3000:]
    assert r["returncode"] == 0 and not r["died"], r["stdout"][-3000:]  # killed on purpose: no failure
    assert r["robots"] == 8
    # the ordering factor counts the 6 robots still running (the measurement excludes the killed ones)
    assert r["formed"] and r["final_delta"] >= 0.8, r["stdout"][-3000:]
    assert abs(r["formed_at"] - 51.6) <= SLACK, r["formed_at"]
    assert set(r["final_positions"]) == {"0", "1", "3", "4", "6", "7"}


def test_the_kinematic_backend_forms_the_perimeter_through_the_same_nodes(tmp_path, ros_env):
    """`--physics kinematic` (sim/flat_world.py): the same world node, robots and measurement over DDS, the
    bodies level discs in numpy; the call still spreads by relay only, and seed 1 forms the perimeter."""
    r = run_swarm(tmp_path / "kinematic", 1, ros_env, "--physics", "kinematic", "--nodes-per-process", "4")
    world_log = (tmp_path / "kinematic" / "logs" / "world.log").read_text()
    assert "physics kinematic" in world_log, world_log[-2000:]
    check_relay_only(r)
    print(f"kinematic seed 1: formed at {r['formed_at']}, first on the target area at {r['first_on_target']}, "
          f"wall {r['wall_time']:.0f} s")
    assert r["formed"] and r["final_delta"] >= 0.8, r["stdout"][-3000:]
    assert abs(r["formed_at"] - KINEMATIC_FORMED_AT) <= SLACK, r["formed_at"]
