"""Self-assembly up a ramp over real processes: 10 robot processes + the pybullet world on
test/data/ramp_foot.yaml, a 20 deg ramp that stops one robot (1.68 N of weight along it against 1.5 N of
motor) between the start and the light. The robots' own layer 5 (held at the foot with no drop ahead: the
ASSEMBLE_HINGED call, docking at the tail, hinged links over /world/link, the climb, letting go) must get
the swarm up: at least 5 robots past the crest and one on the target area, in at least 2 of 3 seeds, decided
as the perimeter test does (stop at 2 climbs, or at the second failure). The rate with the full search
(slope_group.yaml, 5 seeds) is in docs/assembly.md.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BOUND = 200.0  # sim s
CREST = 3.5  # m: the ramp rises from x = 2.5 to the plateau at x = 3.5
SCENARIO = Path(__file__).resolve().parents[1] / "data" / "ramp_foot.yaml"
pytestmark = pytest.mark.timeout(900)


def run_ramp(out: Path, seed: int, ros_env: dict) -> tuple[dict, str, str]:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", str(seed),
           "--duration", str(BOUND), "--until-formed", "--real-time-factor", "1.5", "--out", str(out),
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "25", "--no-markers"]
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=600)
    res = json.loads((out / "result.json").read_text())
    assert r.returncode == 0 and not res["died"], r.stdout[-3000:]
    logs = "\n".join(p.read_text(errors="replace") for p in sorted((out / "logs").glob("robot_*.log")))
    world = (out / "logs" / "world.log").read_text(errors="replace")
    return res, logs, world


def test_swarm_climbs_the_ramp_as_a_hinged_chain_in_2_of_3_seeds(tmp_path, ros_env):
    outcomes, climbed = [], []
    for seed in (1, 2, 3):
        res, logs, world = run_ramp(tmp_path / f"seed{seed}", seed, ros_env)
        attached = re.findall(r"link attach (\d+)-(\d+): ok", logs)
        hinged = len(re.findall(r"attach=True hinge=True: robots \d+ and \d+ hinged", world))
        rigid = len(re.findall(r"attach=True hinge=False: robots \d+ and \d+ linked", world))
        up = [rid for rid, (x, _) in res["final_positions"].items() if x > CREST]
        outcomes.append((seed, len(attached), hinged, up, res["first_on_target"]))
        print(f"seed {seed}: {len(attached)} links made ({hinged} hinged by the world), past the crest {up}, "
              f"first on the target area {res['first_on_target']}")
        assert rigid == 0 and (hinged > 0 or not attached), f"seed {seed}: a ramp's links are hinged ({rigid} rigid)"
        # nobody gets up without a chain: one robot stops at the foot
        assert attached or not up, f"seed {seed}: {up} climbed with no link made"
        if len(attached) >= 7 and len(up) >= 5 and res["first_on_target"] is not None:
            climbed.append(seed)
        if len(climbed) >= 2 or len(outcomes) - len(climbed) >= 2:
            break
    assert len(climbed) >= 2, f"the swarm climbed in {len(climbed)} of {len(outcomes)} seeds (seed, links, hinged, up, on target): {outcomes}"
