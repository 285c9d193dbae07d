"""Liveness and shutdown: a robot process alive but silent (SIGSTOP) is reported wedged by id and the
launcher exits non-zero (--restart-wedged: restarted once, its log kept); a robot or the world stopped by quick SIGINTs and a SIGTERM prints its summary and no
traceback."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pids import alive, launcher_pids, reap, start_swarm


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


def test_forged_states_do_not_mask_a_wedged_robot_of_a_keyed_swarm(tmp_path, ros_env):
    """With the swarm key: robot 1 stopped, and an attacker without the key publishing RobotStates under its id,
    unsigned, mis-tagged and stamped ahead (the forgery that once masked a wedge for good). The launcher's
    measurement refuses them and still names robot 1 wedged."""
    from collabots_msgs.msg import RobotState
    from rclpy.qos import qos_profile_sensor_data
    from ros_probe import probe_node
    from rosgraph_msgs.msg import Clock

    from collabots_ros.nodes import convert
    from collabots_ros.nodes.robot_swarm import POSE_QOS
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    out = tmp_path / "run"
    proc = start_swarm(out, dict(ros_env), 3, "--free-running", "--progress", "1", "--wedged-after", "3",
                       "--robot-param", f"swarm_key_file:={key}")
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=2.0, timeout=60)
        assert pids, "".join(lines)
        with probe_node(ros_env, "forger") as node:
            clock: list = []
            node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock), qos_profile_sensor_data)
            pub = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
            assert node.spin_until(lambda: bool(clock), 20)
            os.kill(pids["robot_1"], signal.SIGSTOP)
            reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
            reader.start()
            deadline = time.monotonic() + 40
            while time.monotonic() < deadline and not any("wedged [1]" in ln for ln in lines):
                t = clock[-1].sec + clock[-1].nanosec * 1e-9
                for ahead, mac in ((1.0, b""), (1.0, bytes(32)), (60.0, b"")):
                    m = RobotState(robot_id=1, x=1.0, y=1.0, mac=list(mac))
                    m.header.stamp, m.header.frame_id = convert.to_time(t + ahead), "world"
                    pub.publish(m)
                node.spin_until(lambda: False, 0.05)
        assert any("wedged [1]" in ln for ln in lines), "".join(lines)
        os.kill(pids["robot_1"], signal.SIGCONT)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        reader.join(timeout=10)
        assert proc.returncode == 1, "".join(lines)[-2000:]
        res = json.loads((out / "result.json").read_text())
        assert res["wedged"] == [1] and res["measurement_rejected"].get("unsigned message", 0) > 0, res
    finally:
        reap(proc, pids)


@pytest.mark.timeout(240)
@pytest.mark.parametrize("robots,per_process,stopped", [(3, 1, "robot_1"), (4, 2, "robots_2-3")],
                         ids=["unpacked", "packed"])
def test_restart_wedged_restarts_the_process_once_and_keeps_its_log(tmp_path, ros_env, robots, per_process, stopped):
    """Free-running with --restart-wedged: a robot process stopped (SIGSTOP) is reported wedged once per robot,
    restarted once (a packed process of two silent robots too), and its log keeps the stopped process's lines,
    a restart line, then the new process's, which runs on and hears its neighbours until the end."""
    out = tmp_path / "run"
    proc = start_swarm(out, dict(ros_env), robots, "--free-running", "--progress", "1", "--wedged-after", "3",
                       "--restart-wedged", "--nodes-per-process", str(per_process))
    group = [1] if per_process == 1 else [2, 3]
    pids, lines = {}, []
    try:
        pids = launcher_pids(proc, out, lines, after_sim=2.0, timeout=90)
        assert pids, "".join(lines)
        old = pids[stopped]
        os.kill(old, signal.SIGSTOP)
        log = out / "logs" / f"{stopped}.log"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(f"restarting {stopped}" in ln for ln in lines):
            lines.append(proc.stdout.readline())
        assert any(f"restarting {stopped} (pid {old}" in ln for ln in lines), "".join(lines)
        deadline, fresh = time.monotonic() + 20, old  # the line comes before the stop and the new start
        while time.monotonic() < deadline and fresh == old:
            time.sleep(0.2)
            fresh = json.loads((out / "pids.json").read_text()).get(stopped, old)
        assert fresh != old and alive(fresh), (old, fresh)
        # the new process comes up and runs a while (the old one's pass and the next ones restart nothing more)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and log.read_text().split("----- restarted")[-1].count(" up: ") < len(group):
            lines.append(proc.stdout.readline())
        for _ in range(8):  # progress lines, a sim s apart
            lines.append(proc.stdout.readline())
        assert alive(fresh)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=60)
        text = "".join(lines) + rest
        assert proc.returncode == 1, text
        assert text.count(f"restarting {stopped}") == 1, text
        assert "swarm: restarting" not in text.replace(f"swarm: restarting {stopped}", ""), text
        for rid in group:
            assert text.count(f"robot {rid} ({stopped}, pid {old}) is alive but silent") == 1, text
        assert text.count("is alive but silent") == len(group), text
        assert json.loads((out / "result.json").read_text())["wedged"] == group
        kept = log.read_text()
        before, marker, after = kept.partition("----- restarted by the launcher")
        assert marker and kept.count("----- restarted") == 1, kept
        assert f"pid {old} (robots {','.join(map(str, group)) if per_process == 1 else f'{group[0]}-{group[-1]}'})" \
            in after.splitlines()[0], kept
        for rid in group:  # the stopped process's lines are still there; the new one's follow, to its summary
            assert f"robot {rid} up: " in before and f"robot {rid}: delivered" not in before, kept
            summary = next(ln for ln in after.splitlines() if f"robot {rid}: delivered" in ln)
            assert int(summary.split("delivered ")[1].split(",")[0]) > 0, summary
    finally:
        for p in pids.values():
            if alive(p):
                os.kill(p, signal.SIGCONT)
        reap(proc, pids)
        if (out / "pids.json").exists():
            reap(proc, json.loads((out / "pids.json").read_text()))


def test_restart_wedged_is_refused_in_lockstep(tmp_path):
    """In lockstep a silent robot stops the clock and the world ends the run: nothing to restart into. One
    line, exit 2, before anything starts."""
    r = subprocess.run([sys.executable, "-m", "collabots_ros.swarm", "--restart-wedged", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("swarm: --restart-wedged needs --free-running: in lockstep a silent robot stops the "
                                "world's clock and the run ends after --lockstep-timeout wall s (docs/lockstep.md)"), r.stderr
    assert not (tmp_path / "o").exists()


SCENARIO = Path(__file__).resolve().parents[2] / "test" / "data" / "flood.yaml"
NODES = {  # args, the line that says it is up, its summary
    "robot": (["collabots_ros.nodes.robot", "--ros-args", "-p", "robot_id:=0", "-r", "__ns:=/robot_0"],
              "robot 0 up:", "robot 0: delivered"),
    # no robot comes: the world publishes its clock and sensors at 0 while it waits, then runs
    "world": (["collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}", "-p", "wait_for_robots:=2.0",
               "-p", "real_time_factor:=1.0"], "world up:", "world: stopped at sim time"),
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_quick_signals_while_stopping_leave_no_traceback(ros_env, name):
    args, up, summary = NODES[name]
    proc = subprocess.Popen([sys.executable, "-m", *args], env=dict(ros_env),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 90.0  # a loaded machine takes a while to import and start a node
        while not any(up in ln for ln in lines) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert any(up in ln for ln in lines), "".join(lines)
        time.sleep(1.0)  # up and publishing
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGINT):
            proc.send_signal(sig)  # more arrive while it stops and writes its summary
            time.sleep(0.01)
        proc.wait(timeout=20)
        reader.join(timeout=10)
        err = "".join(lines)
        assert "Traceback" not in err, err
        assert summary in err, err  # the summary was written
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
