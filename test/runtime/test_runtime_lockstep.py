"""Lockstep (docs/lockstep.md): the same seed and scenario give the same run over real processes, whatever the
load or the packing. Three runs of the 8-robot perimeter scenario for 10 sim s: one robot per process as
fast as the machine allows; the same with a busy loop on every core; three robot nodes per process (the
paced and the free-running cases: bench/bench_lockstep.py, docs/benchmarks.md). Compared field by field: result.json (every field but wall-clock ones
and paths), the ordering-factor series, and the /world/ground_truth and /swarm/pose messages of the bags,
byte for byte.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from runs import COMPARED_TOPICS, bag_content, comparable, differences

SCENARIO = Path(__file__).resolve().parents[1] / "data" / "perimeter8.yaml"
DURATION = 10.0
pytestmark = pytest.mark.timeout(600)


def run(out: Path, ros_env: dict, *extra: str, freeze: str | None = None) -> tuple[dict, str, dict[str, list[bytes]]]:
    """One run; freeze: the name of a robot process to stop (SIGSTOP) as soon as out/pids.json lists it,
    before it can say HELLO (the launcher's start-up watch must restart it)."""
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", "5",
           "--duration", str(DURATION), "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"],
           "--no-markers", "--no-plots", "--record", str(out / "run.mcap"), "--record-exclude", "/robot_*/sensors", *extra]
    proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    frozen = None
    try:
        while freeze and frozen is None and proc.poll() is None:
            try:
                frozen = json.loads((out / "pids.json").read_text()).get(freeze)
            except (OSError, ValueError):
                pass
            if frozen is not None:
                os.kill(frozen, signal.SIGSTOP)
            time.sleep(0.01)
        stdout, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, stdout[-5000:]
    if freeze:
        assert f"restarting {freeze} (pid {frozen})" in stdout, stdout[-3000:]
    return comparable(out / "result.json"), (out / "series.csv").read_text(), bag_content(out / "run.mcap")


def hog(n: int) -> list[subprocess.Popen]:
    """A busy loop per core: the machine at full load while the run goes on. At the lowest priority, so in the
    suite (where other tests load the cores too) it takes only the cycles nothing else wants."""
    return [subprocess.Popen([sys.executable, "-c", "import os; os.nice(19)\nwhile True: pass"]) for _ in range(n)]


def test_the_same_seed_gives_the_same_run_loaded_and_packed(tmp_path, ros_env):
    base = run(tmp_path / "base", ros_env, "--nodes-per-process", "1")
    res, series, bag = base
    assert res["sim_time"] >= DURATION - 0.3 and not res["died"] and res["max_delta"] >= 0.0, res
    assert len(bag["/world/ground_truth"]) >= 5 * DURATION - 2 and len(bag["/swarm/pose"]) >= 8 * 5 * DURATION - 16
    hogs = hog(os.cpu_count() or 2)
    try:
        loaded = run(tmp_path / "loaded", ros_env, "--nodes-per-process", "1")
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    packed = run(tmp_path / "packed", ros_env, "--nodes-per-process", "3", freeze="robots_3-5")
    for name, other in (("loaded", loaded), ("packed", packed)):
        r, s, b = other
        diff = differences(res, r)
        assert not diff, f"{name}: result.json differs: {str(diff)[:2000]}"
        assert s == series, f"{name}: the ordering-factor series differs"
        for topic in COMPARED_TOPICS:
            assert b[topic] == bag[topic], f"{name}: {topic} differs ({len(b[topic])} against {len(bag[topic])})"


def test_a_run_that_records_no_swarm_topic_starts_and_records_the_ground_truth(tmp_path, ros_env):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO),
                        "--duration", "2", "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--no-plots",
                        "--no-markers", "--nodes-per-process", "8", "--record", str(out / "t.mcap"),
                        "--record-exclude", "/swarm/*", "--record-exclude", "/robot_*"],
                       env=ros_env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    from collabots_ros.bag.reader import BagReader
    topics = {m.topic for m in BagReader(out / "t.mcap").messages()}
    assert "/world/ground_truth" in topics and not any(t.startswith(("/swarm/", "/robot_")) for t in topics), topics
