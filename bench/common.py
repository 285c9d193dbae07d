"""What every benchmark says about where and on what its figures were taken: the machine, the code, the load.

    from bench.common import machine, commit, load_average   (bench/ scripts run from the repository root)
"""
from __future__ import annotations

import os
import platform
import statistics
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def machine() -> str:
    model = ""
    try:
        model = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                     if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{os.cpu_count()} cores, {model}, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def commit(tree: Path = ROOT, code: tuple[str, ...] = ("collabots_ros", "config", "msg_defs")) -> str:
    """The code a run measured: the short commit of `tree`, '+' when its `code` paths had changes (the code
    only: a runs file or a table may change while a sweep runs)."""
    try:
        head = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no", "--", *code],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+" if dirty else "")


def load_average() -> float:
    return os.getloadavg()[0]


def median(xs) -> float:
    xs = list(xs)
    return statistics.median(xs) if xs else float("nan")


def wait_for_idle(limit: float = 2.5, timeout: float = 600.0) -> float:
    """Wait (up to timeout wall s) until the 1-minute load average is below limit; returns it."""
    import time
    end = time.monotonic() + timeout
    while load_average() >= limit and time.monotonic() < end:
        time.sleep(5.0)
    return load_average()


def emit(lines: list[str], path: str | None) -> None:
    """Print a benchmark's table, and write it to path (a docs/_bench_*.md snippet) when given."""
    text = "\n".join(lines) + "\n"
    print(text)
    if path:
        Path(path).write_text(text)
