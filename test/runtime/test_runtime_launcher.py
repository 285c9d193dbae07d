"""The `swarm` launcher: a robot killed from outside is reported by name; Ctrl-C leaves nothing behind."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pids import alive, launcher_pids, reap, start_swarm

ROOT = Path(__file__).resolve().parents[2]


def test_launcher_reports_dead_robot_and_ctrl_c_cleans_up(tmp_path, ros_env):
    out = tmp_path / "run"
    proc = start_swarm(out, dict(ros_env), 4, "--progress", "2")
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=3.0, timeout=90)
        assert pids, "".join(lines)
        os.kill(pids["robot_2"], signal.SIGKILL)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if "robot_2 exited unexpectedly" in line:
                break
        assert any("robot_2 exited unexpectedly" in ln for ln in lines), "".join(lines)
        # the rest keep running
        time.sleep(2.0)
        assert all(alive(p) for n, p in pids.items() if n != "robot_2")
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=60)  # a hang guard; how long it takes: test/timings.py
        assert proc.returncode == 1, rest  # non-zero: a child died
        assert "died unexpectedly: robot_2" in rest, rest
        assert (out / "series.csv").is_file() and (out / "ordering.png").is_file()
        left = [n for n, p in pids.items() if alive(p)]
        assert not left, f"left behind: {left}"
    finally:
        reap(proc, pids)


def test_ctrl_c_ends_an_experiment_not_only_its_current_run(tmp_path, ros_env):
    """Ctrl-C (SIGINT to the process group) during the first of two runs: the experiment stops there with
    128 + 2, says so in one line, keeps no record of the cut-short run and leaves no process behind."""
    out = tmp_path / "trails"
    cmd = [sys.executable, "-m", "collabots_ros.cli", "experiment", "trails", "--plan", "wall:on", "--seeds", "2",
           "--duration", "60", "--real-time-factor", "1.0", "--out", str(out)]
    proc = subprocess.Popen(cmd, env=dict(ros_env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    run = out / "wall" / "on" / "seed1"
    pids = {}
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not pids:
            if (run / "pids.json").exists() and (run / "logs" / "robot_0.log").exists():
                time.sleep(3.0)  # the run is under way
                pids = json.loads((run / "pids.json").read_text())
            time.sleep(0.2)
        assert pids, "the first run never started"
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=40)
        assert proc.returncode == 128 + signal.SIGINT, stdout + stderr
        assert "stopped by signal 2 during wall on seed 1" in stderr, stderr
        assert "Traceback" not in stderr, stderr
        assert "[2/2]" not in stdout, stdout  # the next run never started
        results = out / "results.json"
        assert not results.exists() or json.loads(results.read_text())["runs"] == []
        left = [n for n, p in pids.items() if alive(p)]
        assert not left, f"left behind: {left}"
    finally:
        reap(proc, pids)
