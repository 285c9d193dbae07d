"""A short real `swarm` run: the markers child is started and recorded, arena.png is written."""
from __future__ import annotations

import json
import subprocess
import sys

from collabots_ros.bag.reader import BagReader
from collabots_ros.launcher.command_line import parse_args


def test_swarm_run_records_markers_and_writes_the_arena_picture(tmp_path, ros_env):
    out, bag = tmp_path / "run", tmp_path / "run.mcap"
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "small", "--robots", "2", "--duration", "6",
           "--domain-id", ros_env["ROS_DOMAIN_ID"], "--out", str(out), "--record", str(bag), "--quiet",
           "--real-time-factor", "1.0",  # paced: as fast as possible, the world can end before the measurement matched it
           "--record-exclude", "/robot_*/proximity"]
    r = subprocess.run(cmd, check=False, env=ros_env, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    result = json.loads((out / "result.json").read_text())
    assert result["arena_png"] == str(out / "arena.png") and (out / "arena.png").stat().st_size > 10_000
    assert (out / "logs" / "markers.log").exists()
    topics = {name: t.message_count for name, t in BagReader(bag).topics.items()}
    assert topics.get("/swarm/markers", 0) >= 10, topics
    assert topics.get("/swarm/measure/ordering_factor", 0) >= 10 and topics.get("/swarm/measure/velocity", 0) >= 10


def test_markers_can_be_left_out():
    assert parse_args(["--no-markers"]).no_markers and not parse_args([]).no_markers
