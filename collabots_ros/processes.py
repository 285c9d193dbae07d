"""Child processes of a swarm run: isolated DDS environment, start, watch, and a stop that always ends them.

Under load some rclpy processes ignore SIGINT and SIGTERM during shutdown (seen with 50 robot
processes on 2 cores), so stopping escalates SIGINT -> SIGTERM -> SIGKILL, per process group, and checks
that nothing is left.
No rclpy import: the launcher and the test harness use this before any node exists.
"""
from __future__ import annotations

import ctypes
import fcntl
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Self

from collabots_ros.config_paths import PACKAGE

DOMAIN_MIN, DOMAIN_MAX = 1, 101  # ROS_DOMAIN_ID range that stays clear of other port ranges
# UDP only, never shared memory: a process SIGKILLed while it holds a Fast DDS shared-memory port mutex
# can block the others for good (seen once: the world froze in Port::regenerate_port). The LOCALHOST
# discovery range would make rmw_fastrtps add shared memory over any profile, so the range is
# SYSTEM_DEFAULT and the profile (config/fastdds/) keeps traffic on 127.0.0.1 or on the network.
LOCALHOST_PROFILE = "localhost_udp.xml"
NETWORK_PROFILE = "network_udp.xml"
# what isolated_env sets (or removes); a launcher applies the same to its own in-process participant
DDS_ENV_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION",
                "FASTDDS_DEFAULT_PROFILES_FILE", "ROS_DISCOVERY_SERVER")
# removed: each one would bring back shared memory or data-sharing, or point discovery elsewhere
DDS_ENV_REMOVED = ("RMW_FASTRTPS_USE_QOS_FROM_XML", "FASTDDS_BUILTIN_TRANSPORTS", "ROS_STATIC_PEERS",
                   "ROS_SUPER_CLIENT", "FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_LOCALHOST_ONLY")


def fastdds_profile(name: str) -> Path:
    """A Fast DDS XML profile of config/fastdds/: the installed share (ament index) first, else the source tree."""
    tried = []
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
        try:
            tried.append(Path(get_package_share_directory(PACKAGE)) / "config" / "fastdds" / name)
        except (PackageNotFoundError, ValueError, LookupError, OSError):  # no AMENT_PREFIX_PATH: not installed
            pass
    except ImportError:
        pass
    tried.append(Path(__file__).resolve().parent.parent / "config" / "fastdds" / name)
    for p in tried:
        if p.is_file():
            return p
    raise FileNotFoundError(f"Fast DDS profile '{name}' not found (tried {', '.join(map(str, tried))})")


def isolated_env(domain_id: int, base: dict[str, str] | None = None, *, network: bool = False,
                 discovery_server: str | None = None, sees_all: bool = False) -> dict[str, str]:
    """Environment for a child in its own DDS domain, over UDP only.

    network=False: peers on this host only (127.0.0.1). network=True: peers on every interface, for a
    swarm split over hosts. discovery_server ("IP:PORT[;IP:PORT]"): discover through Fast DDS discovery
    servers instead of multicast/unicast announcements. sees_all: with a server, learn of every
    topic, not only of those it publishes or subscribes (a recorder discovering what to record).
    """
    if not DOMAIN_MIN <= domain_id <= DOMAIN_MAX + 100:
        raise ValueError(f"domain id must be in {DOMAIN_MIN}..{DOMAIN_MAX + 100} (got {domain_id})")
    env = dict(os.environ if base is None else base)
    for k in DDS_ENV_REMOVED + ("ROS_DISCOVERY_SERVER",):
        env.pop(k, None)
    profile = fastdds_profile(NETWORK_PROFILE if network else LOCALHOST_PROFILE)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="SYSTEM_DEFAULT",
               RMW_IMPLEMENTATION="rmw_fastrtps_cpp", FASTDDS_DEFAULT_PROFILES_FILE=str(profile),
               PYTHONUNBUFFERED="1")
    if discovery_server:
        env["ROS_DISCOVERY_SERVER"] = discovery_server
        if sees_all:  # a plain client hears only of endpoints that match its own
            env["ROS_SUPER_CLIENT"] = "TRUE"
    return env


def apply_dds_env(env: dict[str, str], target=None) -> None:
    """Make this process's own participants use env's DDS settings (before rclpy.init reads them)."""
    target = os.environ if target is None else target
    for k in DDS_ENV_KEYS + DDS_ENV_REMOVED:
        if k in env:
            target[k] = env[k]
        else:
            target.pop(k, None)


def free_udp_port(host: str = "127.0.0.1") -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def discovery_server_cmd(listen: str, port: int, server_id: int = 0) -> list[str]:
    """Fast DDS's discovery server on listen:port (the program `fastdds discovery` runs, called directly:
    its Python front end needs psutil, which the wheels do not pull in)."""
    for d in (Path(sys.prefix) / "bin", Path(sys.executable).parent):
        exe = d / "fast-discovery-server"
        if exe.is_file() and os.access(exe, os.X_OK):
            break
    else:
        found = shutil.which("fast-discovery-server")
        if found:
            exe = Path(found)
        else:
            fastdds = shutil.which("fastdds")
            if not fastdds:
                raise FileNotFoundError("no Fast DDS discovery server found (fast-discovery-server or fastdds)")
            return [fastdds, "discovery", "-i", str(server_id), "-l", listen, "-p", str(port)]
    # 42 = the tool's "server" command, which `fastdds discovery` passes first
    return [str(exe), "42", "-i", str(server_id), "-l", listen, "-p", str(port)]


class DomainLease:
    """Hold a ROS_DOMAIN_ID no other collabots run on this machine holds (an flock per id)."""

    def __init__(self, preferred: int | None = None):
        self.domain_id: int | None = None
        self._fh: IO | None = None
        self._preferred = preferred

    def __enter__(self) -> Self:
        order = list(range(DOMAIN_MIN, DOMAIN_MAX + 1))
        start = self._preferred if self._preferred is not None else os.getpid() % len(order)
        order = order[start % len(order):] + order[:start % len(order)]
        lockdir = Path(tempfile.gettempdir())
        for d in order:
            fh = open(lockdir / f"collabots-domain-{d}.lock", "w")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.domain_id, self._fh = d, fh
            return self
        raise RuntimeError("no free ROS_DOMAIN_ID in 1..101 (every one is held by another run)")

    def __exit__(self, *exc) -> None:
        if self._fh:
            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None


@dataclass
class Child:
    name: str
    cmd: list[str]
    proc: subprocess.Popen
    log_path: Path | None
    started: float = field(default_factory=time.monotonic)
    expected_exit: bool = False  # set when we asked it to stop

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log_tail(self, n: int = 20) -> str:
        if self.log_path is None or not self.log_path.exists():
            return ""
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])


class ProcessGroup:
    """Start children in their own sessions; stop all of them for sure."""

    def __init__(self, log_dir: Path | None = None):
        self.children: list[Child] = []
        self.log_dir = Path(log_dir) if log_dir else None
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, cmd: list[str], env: dict[str, str] | None = None,
              capture: bool = True, keep_log: str | None = None) -> Child:
        """Start `name` with its output in log_dir/name.log. keep_log (a restart): the log is not started anew
        but appended to, after a marker line "----- <keep_log> -----", so the replaced process's lines stay."""
        log_path = (self.log_dir / f"{name}.log") if (self.log_dir and capture) else None
        out = open(log_path, "a" if keep_log is not None else "w") if log_path else (subprocess.DEVNULL if capture else None)  # noqa: SIM115 (closed below, once Popen has it)
        if log_path and keep_log is not None:
            out.write(f"----- {keep_log} -----\n")
            out.flush()
        try:
            proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=out,
                                    stderr=subprocess.STDOUT if capture else None,
                                    start_new_session=True, preexec_fn=_die_with_parent)  # noqa: PLW1509 (one prctl call)
        finally:
            if log_path:
                out.close()
        child = Child(name, cmd, proc, log_path)
        self.children.append(child)
        return child

    def unexpected_exits(self) -> list[Child]:
        return [c for c in self.children if not c.alive() and not c.expected_exit]

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.alive()]

    def stop(self, child: Child, sigint_wait: float = 3.0, sigterm_wait: float = 2.0) -> int | None:
        self._stop([child], sigint_wait, sigterm_wait)
        return child.proc.returncode

    def stop_all(self, sigint_wait: float = 4.0, sigterm_wait: float = 2.0) -> None:
        self._stop(list(self.children), sigint_wait, sigterm_wait)

    def stop_all_but(self, keep: Child, sigint_wait: float = 4.0, sigterm_wait: float = 2.0) -> None:
        """Every child but `keep` (the recorder, stopped after the others)."""
        self._stop([c for c in self.children if c is not keep], sigint_wait, sigterm_wait)

    def _stop(self, children: list[Child], sigint_wait: float, sigterm_wait: float) -> None:
        for c in children:
            c.expected_exit = True
        for sig, wait in ((signal.SIGINT, sigint_wait), (signal.SIGTERM, sigterm_wait),
                          (signal.SIGKILL, 5.0)):
            live = [c for c in children if c.alive()]
            if not live:
                break
            for c in live:
                _signal_group(c.proc, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(c.alive() for c in live):
                time.sleep(0.05)
        for c in children:
            # the process may be gone while its group (a re-exec'd child) is not
            _signal_group(c.proc, signal.SIGKILL)
            try:
                c.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the process that started it dies, however it dies.

    Children run in their own sessions (so a stop reaches their whole group), which a signal to the
    launcher's group does not reach; a launcher killed outright (SIGKILL, a test's timeout) would
    leave them running without this. SIGTERM, not SIGKILL: the recorder closes its bag on it.
    """
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: stop_all() is then the only guarantee


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
