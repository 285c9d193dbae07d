"""Processes a test started: whether one is still there (a zombie is gone for our purposes), and the pids
of a launcher's children once its run is under way."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def start_swarm(out: Path, env: dict[str, str], robots: int, *extra: str) -> subprocess.Popen:
    """`swarm` on the small scenario for up to 300 sim s at 1.0x in the test's domain, in a session of its own
    (a test signals its group), its output (stdout and stderr) read line by line."""
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "small", "--robots", str(robots),
           "--duration", "300", "--real-time-factor", "1.0", "--domain-id", env["ROS_DOMAIN_ID"],
           "--out", str(out), *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def launcher_pids(proc, out: Path, lines: list[str], after_sim: float, timeout: float) -> dict[str, int]:
    """Read the launcher's progress lines (kept in `lines`) until one is past sim `after_sim` s, then its
    children's pids from out/pids.json ({} if that did not happen within `timeout` wall s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if "sim " in line and "|" in line and (out / "pids.json").exists():
            pids = json.loads((out / "pids.json").read_text())
            if float(line.split("sim")[1].split("s")[0]) > after_sim:
                return pids
    return {}


def reap(proc, pids: dict[str, int]) -> None:
    """After a test of a launcher: kill its process group if it is still running, and every child of it still
    there (SIGCONT first, for one a test had stopped)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    for p in pids.values():
        if alive(p):
            os.kill(p, signal.SIGCONT)
            os.kill(p, signal.SIGKILL)
