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


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """COLLABOTS_TEST_CPU=FILE: append each test's CPU seconds (this worker and every child it waited for)
    and wall seconds to FILE, one JSON line per test. The CPU figure does not depend on the machine's load,
    so it says what a test costs while other work runs (tools/test_cost.py sums it)."""
    path = os.environ.get("COLLABOTS_TEST_CPU")
    if not path:
        yield
        return
    import json
    import resource
    import time

    def cpu() -> float:
        s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime

    c0, t0 = cpu(), time.monotonic()
    yield
    line = json.dumps({"test": item.nodeid, "cpu": round(cpu() - c0, 2), "wall": round(time.monotonic() - t0, 2)})
    with open(path, "a", encoding="utf-8") as f:
        f.write(line + "\n")


def pytest_collection_modifyitems(session, config, items):
    """Longest tests first (test/durations.txt): with the workers pulling tests off one queue, the long
    multi-process runs overlap each other and the short tests fill the gaps, instead of one long run
    starting last and running alone. A test not listed keeps its place after the listed ones. The order is
    no part of any outcome: a test that kills robots of a module's run starts a run of its own."""
    hints: dict[str, float] = {}
    for line in (ROOT / "test" / "durations.txt").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            seconds, nodeid = line.split(maxsplit=1)
            hints[nodeid] = float(seconds)
    items.sort(key=lambda item: -hints.get(item.nodeid, 0.0))  # stable: the rest keep collection order
