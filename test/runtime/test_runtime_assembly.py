"""Self-assembly over real processes: robot processes + the pybullet world, the robots' own layer 5 (terrain
detection, the call, docking, /world/link service, heading consensus, detach) and nothing else. Each run stops
once 3 robots reached the target area holding no link (--until-reached 3: the chain let them go); each test
asks for 2 of 3 seeds, decided as the perimeter test does (stop at 2 successes, or at the second failure).
A lone robot crosses neither: test/sim/test_sim_assembly.py. The rates over more seeds are in docs/assembly.md.

- gap.yaml, 6 robots: a trench wider than one body between the start (x < 1.8 m) and the light (x = 5 m);
  at least 3 robots past it, rigid links (cliff sensor at the lip, ASSEMBLE).
- slope_group.yaml, 10 robots: a 20 deg ramp (x 2.5-3.5 m) steeper than one robot's motors climb, the light
  on the plateau; at least half of them past the crest, hinged links only (a stall at the foot with nothing
  in front, ASSEMBLE_HINGED, docking at the tail, the chain's push, letting go on the plateau).
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

GAP_BOUND = 150.0  # sim s; crossed and on the target area at 70-100 s in the runs measured
TRENCH_FAR_EDGE = 3.1  # m: gap.yaml's trench is 0.20 m wide, centred on x = 3.0
RAMP_BOUND = 200.0  # sim s; 3 let go on the target area at 99-170 s over real processes (10 robots, seeds 1-5)
CREST = 3.5  # m: slope_group's ramp is 1.0 m long, centred on x = 3.0
LET_GO = "robots reached the target area"  # the launcher's stop line for --until-reached
pytestmark = pytest.mark.timeout(900)


def run_swarm(out: Path, scenario: str, robots: int, seed: int, bound: float, ros_env: dict) -> dict:
    """One launcher run at 2x real time (10 robot processes on 2 cores keep it; the benches run 1.5x):
    result.json, plus the robot logs, the world log and whether the launcher stopped at 3 let go."""
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", scenario, "--robots", str(robots),
           "--seed", str(seed), "--duration", str(bound), "--until-reached", "3", "--real-time-factor", "2.0",
           "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "25", "--no-markers"]
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=500)
    res = json.loads((out / "result.json").read_text())
    assert r.returncode == 0 and not res["died"], r.stdout[-3000:]
    logs = out / "logs"
    res["robot_logs"] = "\n".join(p.read_text(errors="replace") for p in sorted(logs.glob("robot*.log")))
    res["world_log"] = (logs / "world.log").read_text(errors="replace")
    res["let_go"] = LET_GO in r.stdout
    return res


def two_of_three(judge) -> None:
    """judge(seed) -> (success, outcome); seeds 1-3 until 2 of 3 is decided."""
    outcomes, ok = [], []
    for seed in (1, 2, 3):
        success, outcome = judge(seed)
        outcomes.append((seed, *outcome))
        if success:
            ok.append(seed)
        if len(ok) >= 2 or len(outcomes) - len(ok) >= 2:
            break
    assert len(ok) >= 2, f"{len(ok)} of {len(outcomes)} seeds: {outcomes}"


def test_swarm_crosses_the_gap_by_linking_up_in_2_of_3_seeds(tmp_path, ros_env):
    def judge(seed: int):
        res = run_swarm(tmp_path / f"gap{seed}", "gap", 6, seed, GAP_BOUND, ros_env)
        attached = re.findall(r"link attach (\d+)-(\d+): ok", res["robot_logs"])
        across = [rid for rid, (x, _) in res["final_positions"].items() if x > TRENCH_FAR_EDGE]
        reached = sorted(res["reached"], key=int)
        print(f"gap seed {seed}: {len(attached)} links made, past the trench {across}, "
              f"reached the target area {reached} by {res['sim_time']:.1f} s")
        # robots cross only linked: nobody gets past the trench without a link having been made
        assert attached or not across, f"seed {seed}: {across} crossed with no link made"
        return bool(attached) and len(across) >= 3 and res["let_go"], (len(attached), across, reached)

    two_of_three(judge)


def test_swarm_climbs_the_ramp_as_a_hinged_chain_in_2_of_3_seeds(tmp_path, ros_env):
    def judge(seed: int):
        res = run_swarm(tmp_path / f"ramp{seed}", "slope_group", 10, seed, RAMP_BOUND, ros_env)
        world = res["world_log"]
        hinged = re.findall(r"attach=True hinge=True: robots \d+ and \d+ hinged", world)
        rigid = re.findall(r"attach=True hinge=False: robots \d+ and \d+ linked", world)
        released = re.findall(r"attach=False hinge=True: robots \d+ and \d+ released", world)
        up = [rid for rid, (x, _) in res["final_positions"].items() if x > CREST]
        print(f"ramp seed {seed}: {len(hinged)} hinged links, {len(released)} released, on the plateau {up}, "
              f"stopped at {res['sim_time']:.1f} s")
        # a ramp's links are hinged, and nobody gets up the ramp without a chain having been made
        assert not rigid, f"seed {seed}: rigid links on a ramp: {rigid}"
        assert hinged or not up, f"seed {seed}: {up} got onto the plateau with no link made"
        return len(up) >= 5 and bool(released) and res["let_go"], (len(hinged), len(released), up)

    two_of_three(judge)
