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


TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float | None:
    """A process's user + system CPU s so far (/proc), None when it is gone."""
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / TICK
    except (OSError, IndexError, ValueError):
        return None


def rss_mb(pid: int) -> float | None:
    """A process's resident set (VmRSS, /proc) in MB, None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def baseline_tree(rev: str, into: Path, who: str) -> Path:
    """The collabots_ros package as of git revision `rev`, unpacked under `into` (put `into` first on
    PYTHONPATH to run it); `who` names the benchmark in the one-line error."""
    import tarfile
    from io import BytesIO
    try:
        blob = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "collabots_ros"], capture_output=True,
                              check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise SystemExit(f"{who}: cannot read revision {rev!r} from git ({e}); pass --baseline REV") from None
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(into, filter="data")
    return into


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
