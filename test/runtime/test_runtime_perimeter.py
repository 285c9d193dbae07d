"""The paper's headline behaviour over real processes: 8 robot processes + the pybullet world search, a
finder's ground sensor finds the target area, the call spreads by relayed chirps only, and (when it
does) the perimeter forms. One run; the fault run kills 2 of the 8 mid-run.

Measured, not asserted here: over this runtime the perimeter forms within 150 sim s in about half of
the seeds (the finder's probe of the disc can stall on real bodies; see docs/behaviour.md). The
kinematic end-to-end tests (test/behaviour/test_behaviour_kinematic.py) assert the 4-of-5 rate.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "perimeter8.yaml"
BOUND = 90.0  # sim s
# robots tick on sim time; a world far faster than they can follow would outrun their control loops
pytestmark = pytest.mark.timeout(900)


def run_swarm(out: Path, seed: int, ros_env: dict, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", str(seed),
           "--duration", str(BOUND), "--until-formed", "--real-time-factor", "1.5", "--out", str(out),
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "10", *extra]
    r = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=600)
    (out / "stdout.txt").write_text(r.stdout + r.stderr)
    res = json.loads((out / "result.json").read_text())
    res["returncode"] = r.returncode
    res["stdout"] = r.stdout
    return res


def test_target_found_and_call_spreads_by_relay_only(tmp_path, ros_env):
    r = run_swarm(tmp_path / "run", 1, ros_env)
    print({k: r[k] for k in ("formed_at", "first_on_target", "max_delta", "sim_time", "wall_time")})
    assert r["returncode"] == 0 and not r["died"], r["stdout"][-3000:]
    assert r["first_on_target"] is not None, "no robot's ground sensor found the target area"
    for rid, how in r["learned"].items():
        # knowledge comes from the ground sensor or from an informed robot within comm_range, never
        # from further away: the chirp reaches only neighbours and spreads by relay
        assert how["by_itself"] or how["in_range"], f"robot {rid} learned the target out of range: {how}"
    if r["formed"]:
        assert r["final_delta"] >= 0.8


def test_killing_2_of_8_leaves_the_rest_running(tmp_path, ros_env):
    r = run_swarm(tmp_path / "fault", 2, ros_env, "--kill", "2@12", "--kill", "5@12")
    assert "killing robot 2" in r["stdout"] and "killing robot 5" in r["stdout"], r["stdout"][-3000:]
    assert r["returncode"] == 0 and not r["died"], r["stdout"][-3000:]  # killed on purpose: no failure
    assert r["sim_time"] > 20.0  # the world and the other six went on
    assert set(r["final_layers"]) >= {"0", "1", "3", "4", "6", "7"}
