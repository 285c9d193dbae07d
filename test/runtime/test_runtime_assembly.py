"""Self-assembly over real processes: 6 robot processes + the pybullet world on gap.yaml, where a trench
wider than one body lies between the start (x < 1.8 m) and the light (x = 5 m). The robots' own layer 5
(cliff sensor at the lip, ASSEMBLE call, docking, /world/link service, heading consensus, detach) must
get the swarm across: at least 3 robots past the trench that reached the target area and were let go
(the run stops there: --until-reached 3), in at least 2 of 3 seeds, decided as the perimeter test does
(stop at 2 crossings, or at the second failure); a lone robot never crosses: test/sim/test_sim_assembly.py. The rate over more seeds is in docs/assembly.md.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BOUND = 150.0  # sim s; crossed and on the target area at 70-100 s in the runs measured
TRENCH_FAR_EDGE = 3.1  # m: gap.yaml's trench is 0.20 m wide, centred on x = 3.0
pytestmark = pytest.mark.timeout(900)


def run_gap(out: Path, seed: int, ros_env: dict) -> tuple[dict, str, str]:
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "gap", "--robots", "6", "--seed", str(seed),
           "--duration", str(BOUND), "--until-reached", "3", "--real-time-factor", "1.5", "--out", str(out),
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--progress", "25"]
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=500)
    res = json.loads((out / "result.json").read_text())
    assert r.returncode == 0 and not res["died"], r.stdout[-3000:]
    logs = "\n".join(p.read_text(errors="replace") for p in sorted((out / "logs").glob("robot_*.log")))
    return res, logs, r.stdout


def test_swarm_crosses_the_gap_by_linking_up_in_2_of_3_seeds(tmp_path, ros_env):
    outcomes, crossed = [], []
    for seed in (1, 2, 3):
        res, logs, stdout = run_gap(tmp_path / f"seed{seed}", seed, ros_env)
        attached = re.findall(r"link attach (\d+)-(\d+): ok", logs)
        across = [rid for rid, (x, _) in res["final_positions"].items() if x > TRENCH_FAR_EDGE]
        let_go = "robots reached the target area" in stdout  # 3 there, holding no link
        outcomes.append((seed, len(attached), across, sorted(res["reached"], key=int)))
        print(f"seed {seed}: {len(attached)} links made, past the trench {across}, "
              f"reached the target area {sorted(res['reached'], key=int)} by {res['sim_time']:.1f} s")
        # robots cross only linked: nobody gets past the trench without a link having been made
        assert attached or not across, f"seed {seed}: {across} crossed with no link made"
        if attached and len(across) >= 3 and let_go:
            crossed.append(seed)
        if len(crossed) >= 2 or len(outcomes) - len(crossed) >= 2:
            break
    assert len(crossed) >= 2, f"the swarm crossed in {len(crossed)} of {len(outcomes)} seeds (seed, links, across, reached): {outcomes}"
