"""The paper's headline behaviour end to end over real processes: 8 robot processes + the pybullet world
search, call each other by relayed chirps and form the perimeter (Δ >= 0.8). Five seeds, one run each;
the relay-only property is checked on every run; a fault run kills 2 of the 8 mid-run.

These are the suite's heaviest tests (about a minute of wall time per run).
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "perimeter8.yaml"
SEEDS = (1, 2, 3, 4, 5)
BOUND = 150.0  # sim s
# robots tick on sim time; a world far faster than they can follow would outrun their control loops
pytestmark = pytest.mark.timeout(1200)
ISOLATED = 7   # placed out of chirp range of every other robot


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


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from collabots_ros.processes import DomainLease, isolated_env
    results = {}
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        for seed in SEEDS:
            results[seed] = run_swarm(tmp_path_factory.mktemp(f"perimeter{seed}"), seed, env)
    return results


def test_perimeter_forms_in_at_least_4_of_5_seeds(runs):
    table = {s: (r["formed_at"], round(r["max_delta"], 2), r["returncode"]) for s, r in runs.items()}
    print("seed: (formed at sim s, max Δ, exit code)", table)
    formed = [s for s, r in runs.items() if r["formed"] and r["formed_at"] <= BOUND]
    assert len(formed) >= 4, table
    for s in formed:
        assert runs[s]["final_delta"] >= 0.8 and runs[s]["returncode"] == 0, runs[s]["stdout"][-2000:]


def test_target_knowledge_spreads_by_relay_only(runs):
    """Every robot that learned the target without being on it heard it from an informed robot within
    comm_range; the isolated robot is never called before a relay chain reaches it."""
    for seed, r in runs.items():
        learned = r["learned"]
        assert learned, f"seed {seed}: nobody learned the target"
        finders = [k for k, v in learned.items() if v["by_itself"]]
        assert finders, f"seed {seed}: the first to know must have found it itself: {learned}"
        for rid, how in learned.items():
            if not how["by_itself"]:
                assert how["in_range"], f"seed {seed}: robot {rid} learned the target out of range: {how}"
        iso = learned.get(str(ISOLATED))
        if iso is not None and not iso["by_itself"]:
            assert iso["nearest_informer"] <= 1.5, iso


def test_killing_2_of_8_still_forms_a_perimeter_of_the_rest(tmp_path, ros_env):
    r = run_swarm(tmp_path / "fault", 1, ros_env, "--kill", "2@12", "--kill", "5@12")
    assert "killing robot 2" in r["stdout"] and "killing robot 5" in r["stdout"], r["stdout"][-3000:]
    assert r["formed"], r["stdout"][-3000:]
    assert r["returncode"] == 0, r["stdout"][-3000:]  # killed on purpose: not a failure
