"""One run of the launcher, as a typed configuration: what `swarm`'s command line says (launcher/command_line.py),
or what an experiment asks for (cli/experiment/), checked the same way. Defaults: specs/launcher.py."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from collabots_ros.processes import DOMAIN_MAX, DOMAIN_MIN
from collabots_ros.specs.launcher import DEFAULTS as D

PROCESSES_PER_CORE = 6  # robot processes per core before they share: each costs a participant and an executor


class UsageError(Exception):
    pass


@dataclass
class RunConfig:
    scenario: str = D["scenario"]
    robots: int = D["robots"]
    scale_arena: bool = False  # the scenario's lengths times sqrt(robots / its count): its density kept
    duration: float | None = None  # sim s at most; None: D["duration"] (D["demo_duration"] with demo)
    real_time_factor: float = D["real_time_factor"]
    seed: int = D["seed"]
    physics: str = D["physics"]  # the world's backend (sim/backends.py)
    free_running: bool = False
    params_file: str | None = None  # None: config/robot.yaml
    world_params_file: str | None = None  # None: config/world.yaml
    controller: str | None = None  # None: the robot_param controller:=..., else the default plug-in
    robot_param: list[str] = field(default_factory=list)  # NAME:=VALUE for every robot
    domain_id: int | None = None  # None: a free one, leased
    nodes_per_process: int = D["nodes_per_process"]
    stagger: float = D["stagger"]
    until_formed: bool = False
    until_reached: int = D["until_reached"]
    target_ordering: float = D["target_ordering"]
    hold: float = D["hold"]
    kills: list[tuple[int, float]] = field(default_factory=list)  # (robot id, sim s)
    record: str | None = None
    record_exclude: list[str] = field(default_factory=list)
    no_markers: bool = False
    no_plots: bool = False  # no PNGs (ordering, arena, pheromone, pattern): batch runs, tests
    out: str = D["out"]
    progress: float = D["progress"]
    demo: bool = False
    wedged_after: float = D["wedged_after"]
    lockstep_timeout: float = D["lockstep_timeout"]
    restart_wedged: bool = False
    quiet: bool = False
    world_only: bool = False
    robots_only: bool = False
    measure_only: bool = False
    ids: list[int] | None = None  # --robots-only: the robots run here
    network: bool = False
    discovery_server: str | None = None  # IP:PORT, 'start' or 'start=IP:PORT'
    world_timeout: float = D["world_timeout"]

    def checked(self) -> RunConfig:
        """Every check of the command line's (UsageError, one line); then the demo's and duration's own values."""
        self.check_values()
        self.check_parts()
        return self

    def check_values(self) -> None:
        """The values one by one (the duration resolved first)."""
        if self.robots < 0 or self.robots > 1024:
            raise UsageError(f"--robots must be in 0..1024 (got {self.robots})")
        if self.scale_arena and not self.robots:
            raise UsageError("--scale-arena needs --robots N (the count the scenario is scaled to)")
        if self.duration is None:
            self.duration = D["demo_duration"] if self.demo else D["duration"]
        if not self.duration > 0:
            raise UsageError(f"--duration must be > 0 (got {self.duration})")
        if self.real_time_factor < 0:
            raise UsageError(f"--real-time-factor must be >= 0 (got {self.real_time_factor})")
        if self.nodes_per_process < 0:
            raise UsageError(f"--nodes-per-process must be >= 0 (got {self.nodes_per_process})")
        if self.domain_id is not None and not DOMAIN_MIN <= self.domain_id <= DOMAIN_MAX + 100:
            raise UsageError(f"--domain-id must be in {DOMAIN_MIN}..{DOMAIN_MAX + 100} (got {self.domain_id})")
        if not (self.stagger >= 0 and math.isfinite(self.stagger)):
            raise UsageError(f"--stagger must be a finite number >= 0 (got {self.stagger})")
        if not (math.isfinite(self.duration) and math.isfinite(self.real_time_factor)):
            raise UsageError("--duration and --real-time-factor must be finite")
        out = Path(self.out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {self.out}: exists and is not a directory")
        if not self.lockstep_timeout >= 1.0:
            raise UsageError(f"--lockstep-timeout must be >= 1 wall s (got {self.lockstep_timeout})")
        if self.until_reached < 0:
            raise UsageError(f"--until-reached must be >= 0 (got {self.until_reached})")
        if not 0 < self.target_ordering <= 1:
            raise UsageError(f"--target-ordering must be in (0, 1] (got {self.target_ordering})")
        for p in self.robot_param:
            if ":=" not in p:
                raise UsageError(f"--robot-param wants NAME:=VALUE (got {p!r})")

    def check_parts(self) -> None:
        """The options together: the parts of a swarm over hosts, what each part may do; then the demo's values."""
        if self.ids is not None and not self.robots_only:
            raise UsageError("--ids goes with --robots-only")
        if (self.world_only or self.robots_only or self.measure_only) and self.domain_id is None:
            raise UsageError("--world-only/--robots-only/--measure-only need --domain-id (every part must join the "
                             "same domain)")
        if self.measure_only and (self.kills or self.restart_wedged or self.record):
            raise UsageError("--measure-only starts no process: --kill, --restart-wedged and --record go with the "
                             "processes' launcher")
        parse_discovery_server(self.discovery_server)
        if self.world_only and self.kills:
            raise UsageError("--world-only runs no robots to --kill")
        if self.restart_wedged and not self.free_running:
            raise UsageError("--restart-wedged needs --free-running: in lockstep a silent robot stops the world's clock "
                             "and the run ends after --lockstep-timeout wall s (docs/lockstep.md)")
        if self.demo:
            self.until_formed = True
            if self.record is None:
                self.record = str(Path(self.out) / "demo.mcap")

    @property
    def ds_listen(self) -> str | None:
        """The address to start this run's discovery server on (None: start none)."""
        return parse_discovery_server(self.discovery_server)[0]

    @property
    def ds_address(self) -> str | None:
        """The address of a running discovery server the participants use (None: none, or the run's own)."""
        return parse_discovery_server(self.discovery_server)[1]


def default_nodes_per_process(robots: int, cores: int | None = None) -> int:
    """One robot per process up to PROCESSES_PER_CORE x cores robots (12 on 2 cores); a larger swarm gets one
    process per core. Every process takes every swarm message and pays a UDP send for each other process
    at every publish, so in lockstep fewer processes cost less: 200 robots ran at 0.45x in 2 processes against
    0.20x in 12 (docs/scaling.md, "Packing")."""
    n_cores = max(1, cores if cores is not None else (os.cpu_count() or 1))
    if robots <= PROCESSES_PER_CORE * n_cores:
        return 1
    return math.ceil(robots / n_cores)


def parse_ids(text: str) -> list[int]:
    """'0-9' or '0,2,5-7' -> sorted robot ids."""
    ids: set[int] = set()
    try:
        for part in filter(None, (x.strip() for x in text.split(","))):
            lo, _, hi = part.partition("-")
            lo_i, hi_i = int(lo), int(hi) if hi else int(lo)
            if lo_i < 0 or hi_i < lo_i:
                raise ValueError
            ids.update(range(lo_i, hi_i + 1))
    except ValueError:
        raise UsageError(f"--ids wants ids or ranges like 0-9 or 0,2,5-7 (got {text!r})") from None
    if not ids:
        raise UsageError(f"--ids names no robot (got {text!r})")
    return sorted(ids)


def parse_kills(texts: list[str]) -> list[tuple[int, float]]:
    """['3@40', ...] -> [(robot id, sim s), ...]."""
    kills = []
    for k in texts:
        try:
            rid, t = k.split("@")
            kills.append((int(rid), float(t)))
        except ValueError:
            raise UsageError(f"--kill wants ID@SIMTIME, e.g. 3@40 (got {k!r})") from None
    return kills


def parse_discovery_server(spec: str | None) -> tuple[str | None, str | None]:
    """(address to start a server on or None, address the participants use or None)."""
    if spec is None:
        return None, None
    if spec == "start":
        return "127.0.0.1:0", None  # port chosen at start
    start = spec.startswith("start=")
    addr = spec[len("start="):] if start else spec
    host, _, port = addr.rpartition(":")
    try:
        ok = bool(host) and 0 < int(port) < 65536 and len(host.split(".")) == 4 and \
            all(0 <= int(o) <= 255 for o in host.split("."))
    except ValueError:
        ok = False
    if not ok:
        raise UsageError(f"--discovery-server wants IP:PORT, 'start' or 'start=IP:PORT' (got {spec!r})")
    return (addr, addr) if start else (None, addr)
