"""Liveness and shutdown: a robot process alive but silent (SIGSTOP) is reported wedged by id and the
launcher exits non-zero; a robot or the world stopped by quick SIGINTs and a SIGTERM prints its summary and no
traceback."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pids import launcher_pids, reap, start_swarm


def test_lockstep_ends_the_run_naming_a_robot_that_stops_answering(tmp_path, ros_env):
    """Lockstep: the world waits for every live robot, so a stopped one stops the clock; after
    --lockstep-timeout wall s the world ends the run naming it, and the launcher reports it wedged, exit 1."""
    out = tmp_path / "run"
    proc = start_swarm(out, ros_env, 3, "--progress", "1", "--lockstep-timeout", "4")
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=2.0, timeout=60)
        assert pids, "".join(lines)
        os.kill(pids["robot_1"], signal.SIGSTOP)
        rest, _ = proc.communicate(timeout=60)
        assert proc.returncode == 1, "".join(lines) + rest
        assert "robots [1] stopped answering the world (lockstep)" in rest, rest
        assert "did not answer period" in rest and "within 4 wall s" in rest, rest
        assert json.loads((out / "result.json").read_text())["wedged"] == [1]
    finally:
        if "robot_1" in pids:
            try:
                os.kill(pids["robot_1"], signal.SIGCONT)
            except ProcessLookupError:
                pass
        reap(proc, pids)


def test_launcher_reports_a_silent_robot_as_wedged(tmp_path, ros_env):
    """Free-running: nothing waits for a stopped robot; the launcher's watch names it once its RobotStates
    stop (--wedged-after sim s)."""
    out = tmp_path / "run"
    proc = start_swarm(out, dict(ros_env), 3, "--free-running", "--progress", "1", "--wedged-after", "3")
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=2.0, timeout=60)
        assert pids, "".join(lines)
        os.kill(pids["robot_1"], signal.SIGSTOP)  # alive, but neither its state nor its status goes out
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any("wedged [1]" in ln for ln in lines):
            lines.append(proc.stdout.readline())
        assert any("robot 1 (robot_1" in ln and ln.rstrip().endswith("wedged") for ln in lines), "".join(lines)
        assert any("wedged [1]" in ln for ln in lines), "".join(lines)  # in the progress line
        os.kill(pids["robot_1"], signal.SIGCONT)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
        assert proc.returncode == 1, rest
        assert "wedged (process alive, no RobotState): robots 1" in rest, rest
        assert json.loads((out / "result.json").read_text())["wedged"] == [1]
    finally:
        reap(proc, pids)


SCENARIO = Path(__file__).resolve().parents[2] / "test" / "data" / "flood.yaml"
NODES = {
    "robot": (["collabots_ros.nodes.robot", "--ros-args", "-p", "robot_id:=0", "-r", "__ns:=/robot_0"],
              "robot 0: delivered"),
    # no robot comes: the world publishes its clock and sensors at 0 while it waits, then runs
    "world": (["collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}", "-p", "wait_for_robots:=2.0",
               "-p", "real_time_factor:=1.0"], "world: stopped at sim time"),
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_quick_signals_while_stopping_leave_no_traceback(ros_env, name):
    args, summary = NODES[name]
    proc = subprocess.Popen([sys.executable, "-m", *args], env=dict(ros_env),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(5.0)  # up and publishing
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGINT):
            proc.send_signal(sig)  # more arrive while it stops and writes its summary
            time.sleep(0.01)
        _, err = proc.communicate(timeout=20)
        assert "Traceback" not in err, err
        assert summary in err, err  # the summary was written
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
