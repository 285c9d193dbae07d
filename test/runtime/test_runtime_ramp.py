"""Self-assembly up a ramp over real processes: 10 robot processes + the pybullet world on slope_group.yaml,
a 20 deg ramp (x 2.5-3.5 m) between the start and the light on the plateau, steeper than one robot's motors
climb. The robots' own layer 5 (a stall at the foot with nothing in front, the ASSEMBLE_HINGED call, docking
at the tail, hinged /world/link requests, the chain's push, letting go on the plateau) must get them up: at
least 3 robots that reached the target area and were let go, in at least 2 of 3 seeds, decided as the
perimeter test does (stop at 2 climbs, or at the second failure). A lone robot stops at the foot, and 7
linked robots do not climb: test/sim/test_sim_assembly.py. The rate over more seeds is in docs/assembly.md.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BOUND = 200.0  # sim s; 3 let go on the target area at 93-139 s in the harness (seeds 0-9, comm_range 1.5 m)
CREST = 3.5  # m: slope_group's ramp is 1.0 m long, centred on x = 3.0
pytestmark = pytest.mark.timeout(900)


def run_ramp(out: Path, seed: int, ros_env: dict) -> tuple[dict, str, str]:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "slope_group", "--seed", str(seed),
           "--duration", str(BOUND), "--until-reached", "3", "--real-time-factor", "1.5", "--out", str(out),
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "25", "--no-markers"]
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=500)
    res = json.loads((out / "result.json").read_text())
    assert r.returncode == 0 and not res["died"], r.stdout[-3000:]
    world = (out / "logs" / "world.log").read_text(errors="replace")
    return res, world, r.stdout


def test_swarm_climbs_the_ramp_as_a_hinged_chain_in_2_of_3_seeds(tmp_path, ros_env):
    outcomes, climbed = [], []
    for seed in (1, 2, 3):
        res, world, stdout = run_ramp(tmp_path / f"seed{seed}", seed, ros_env)
        hinged = re.findall(r"attach=True hinge=True: robots (\d+) and (\d+) hinged", world)
        rigid = re.findall(r"attach=True hinge=False: robots \d+ and \d+ linked", world)
        released = re.findall(r"attach=False hinge=True: robots \d+ and \d+ released", world)
        up = [rid for rid, (x, _) in res["final_positions"].items() if x > CREST]
        reached = sorted(res["reached"], key=int)
        let_go = "robots reached the target area" in stdout
        outcomes.append((seed, len(hinged), len(released), up, reached, round(res["sim_time"], 1)))
        print(f"seed {seed}: {len(hinged)} hinged links, {len(released)} released, on the plateau {up}, "
              f"reached the target area {reached} by {res['sim_time']:.1f} s")
        # a ramp's links are hinged, and nobody gets up the ramp without a chain having been made
        assert not rigid, f"seed {seed}: rigid links on a ramp: {rigid}"
        assert hinged or not up, f"seed {seed}: {up} got onto the plateau with no link made"
        # the run stops once 3 robots reached the target area holding no link: the chain let them go
        if let_go and len(up) >= 3 and released:
            climbed.append(seed)
        if len(climbed) >= 2 or len(outcomes) - len(climbed) >= 2:
            break
    assert len(climbed) >= 2, (f"the swarm climbed in {len(climbed)} of {len(outcomes)} seeds "
                               f"(seed, hinged, released, up, reached, sim s): {outcomes}")
