"""Self-assembly over real processes: robot processes + the pybullet world, the robots' own layer 5 (terrain
detection, the call, docking, the world's links, heading consensus, detach) and nothing else. Each run stops
once 3 robots reached the target area holding no link (--until-reached 3: the chain let them go). In lockstep
(docs/lockstep.md) a seed gives one run whatever the machine does: each test runs seed 1 and asserts what it
gives, its time within SLACK. A lone robot crosses neither: test/sim/test_sim_assembly.py. The rates over
more seeds are in docs/assembly.md.

- gap.yaml, 6 robots: a trench wider than one body between the start (x < 1.8 m) and the light (x = 5 m);
  at least 3 robots past it, rigid links (cliff sensor at the lip, ASSEMBLE).
The hinged chain on a ramp over real processes (slope_group.yaml, 10 robots, seed 1 in lockstep: 9 on the
plateau by 133.0 sim s) is a benchmark run, `python -m bench.bench_assembly --processes --scenario slope_group`
(a minute and a half of both cores); in the suite it is test/sim/test_sim_assembly.py's, in the pybullet
harness, as the rest of layer 5's ramp rules.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

GAP_BOUND = 150.0  # sim s
SLACK = 3.0  # sim s around the time each seed's run stops at
TRENCH_FAR_EDGE = 3.1  # m: gap.yaml's trench is 0.20 m wide, centred on x = 3.0
LET_GO = "robots reached the target area"  # the launcher's stop line for --until-reached
pytestmark = pytest.mark.timeout(600)


def run_swarm(out: Path, scenario: str, robots: int, seed: int, bound: float, ros_env: dict) -> dict:
    """One launcher run (lockstep, as fast as the machine goes): result.json, plus the robot logs, the world
    log and whether the launcher stopped at 3 let go."""
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", scenario, "--robots", str(robots),
           "--seed", str(seed), "--duration", str(bound), "--until-reached", "3",
           "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "25", "--no-markers", "--no-plots",
           "--nodes-per-process", "3"]  # two processes: lockstep makes the packing no part of the run
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=500)
    res = json.loads((out / "result.json").read_text())
    assert r.returncode == 0 and not res["died"], r.stdout[-3000:]
    logs = out / "logs"
    res["robot_logs"] = "\n".join(p.read_text(errors="replace") for p in sorted(logs.glob("robot*.log")))
    res["world_log"] = (logs / "world.log").read_text(errors="replace")
    res["let_go"] = LET_GO in r.stdout
    return res


def test_swarm_crosses_the_gap_by_linking_up(tmp_path, ros_env):
    res = run_swarm(tmp_path / "gap", "gap", 6, 1, GAP_BOUND, ros_env)
    attached = re.findall(r"link attach (\d+)-(\d+): ok", res["robot_logs"])
    across = sorted(rid for rid, (x, _) in res["final_positions"].items() if x > TRENCH_FAR_EDGE)
    print(f"gap seed 1: {len(attached)} links made, past the trench {across}, reached the target area "
          f"{sorted(res['reached'], key=int)} by {res['sim_time']:.1f} s")
    # robots cross only linked: nobody gets past the trench without a link having been made
    assert attached and res["let_go"], (attached, res["sim_time"])
    assert across == ["0", "1", "2", "3", "5"], across
    assert abs(res["sim_time"] - 63.0) <= SLACK, res["sim_time"]
