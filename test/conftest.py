"""Shared fixtures: an isolated DDS domain per test and a process group that always cleans up."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture
def ros_env():
    """Environment for child processes: a ROS_DOMAIN_ID no other run holds, localhost-only discovery."""
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        yield env


@pytest.fixture
def procs(tmp_path, request):
    """Children started here are stopped (SIGINT, SIGTERM, SIGKILL) when the test ends, pass or fail."""
    group = ProcessGroup(log_dir=tmp_path / "logs")
    yield group
    group.stop_all()
    leftovers = group.alive()
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed:
        for c in group.children:
            sys.stderr.write(f"\n--- log of {c.name} (exit {c.proc.returncode}) ---\n{c.log_tail(40)}\n")
    assert not leftovers, f"processes left behind: {[c.name for c in leftovers]}"


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)
