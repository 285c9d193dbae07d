"""The process plumbing every multi-process run stands on: children die with their launcher, the DDS
environment is isolated."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pids import alive

from collabots_ros.processes import DDS_ENV_KEYS, isolated_env

ROOT = Path(__file__).resolve().parent.parent

PARENT = """
import json, sys, time
from collabots_ros.processes import ProcessGroup
g = ProcessGroup()
c = g.start("sleeper", [sys.executable, "-c", "import time; time.sleep(120)"])
print(json.dumps({"child": c.pid}), flush=True)
time.sleep(120)
"""


def test_children_die_when_their_launcher_is_killed_outright():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    parent = subprocess.Popen([sys.executable, "-c", PARENT], env=env, stdout=subprocess.PIPE, text=True)
    child = None
    try:
        child = json.loads(parent.stdout.readline())["child"]
        assert alive(child)
        parent.send_signal(signal.SIGKILL)  # no handler runs, no stop_all(): only the kernel can help
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(child), "child outlived its SIGKILLed launcher"
    finally:
        if parent.poll() is None:
            parent.kill()
        if child and alive(child):
            os.kill(child, signal.SIGKILL)


def test_isolated_env_is_localhost_only_in_its_own_domain():
    env = isolated_env(42, base={"ROS_DISCOVERY_SERVER": "x", "PATH": "/bin"})
    assert env["ROS_DOMAIN_ID"] == "42" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert "ROS_DISCOVERY_SERVER" not in env
    assert set(DDS_ENV_KEYS) <= set(env)
