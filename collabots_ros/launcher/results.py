"""A run's results: SwarmResult, written whole as result.json (standard JSON), beside series.csv and the pictures
(viz/report.py draws them)."""
from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.metrics.experiment import write_series
from collabots_ros.viz import report


def strict_json(value):
    """value with every NaN and infinity as None: result.json is standard JSON (null, not Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


@dataclass
class SwarmResult:
    """One launcher run, as result.json holds it."""
    scenario: str
    robots: int
    seed: int
    sim_time: float
    wall_time: float
    formed: bool
    formed_at: float | None
    first_on_target: float | None
    final_delta: float
    max_delta: float
    died: list[str]
    learned: dict
    final_positions: dict
    final_layers: dict
    series_csv: str
    plot_png: str | None
    bag: str | None
    arena_png: str | None = None
    wedged: list[int] = field(default_factory=list)  # robots whose process was alive but silent
    pheromone_png: str | None = None  # the union of every deposit heard, at the end (viz/pheromone_map.py)
    reached: dict = field(default_factory=dict)  # robot id -> sim s it first reached the target area
    controller: str = "paper"  # the controller plug-in (docs/behaviours.md)
    pattern: dict | None = None  # its metric (metrics/patterns.py): value, threshold, reached, ...
    pattern_png: str | None = None  # that metric beside the ordering factor, over time
    controller_errors: list[str] = field(default_factory=list)  # plug-in failures, one line each (robot stopped)
    measurement_rejected: dict = field(default_factory=dict)  # reason -> inputs the measurement refused
    # lockstep: the swarm messages every robot published through the last period (the world's counts)
    messages_sent: dict = field(default_factory=dict)  # states, chirps, deposits


def finish(plan, loop, m, node, pattern, wall: float, died: list[str]) -> SwarmResult:
    """series.csv, the pictures and result.json of a run that ended; its SwarmResult."""
    out, seed = plan.out, plan.config.seed
    title = report.run_title(plan.scenario.name, plan.n, seed)
    csv = out / "series.csv"
    write_series(m.samples, csv)
    plots = not plan.config.no_plots
    png = report.plot_series(m.samples, out / "ordering.png", title=title) if plots else None
    last = m.last
    res = SwarmResult(scenario=plan.scenario.name, robots=plan.n, seed=seed,
                      sim_time=last.t if last else 0.0, wall_time=wall, formed=m.formed_at is not None,
                      formed_at=m.formed_at, first_on_target=m.first_on_target,
                      final_delta=last.delta if last else 0.0,
                      max_delta=max((s.delta for s in m.samples), default=0.0), died=died,
                      learned={str(k): v for k, v in sorted(m.learned_how.items())},
                      final_positions={str(k): [round(c, 3) for c in v] for k, v in sorted(m.final_positions.items())},
                      final_layers={str(k): v for k, v in sorted(m.layers.items())},
                      series_csv=str(csv), plot_png=str(png) if png else None, bag=plan.config.record,
                      arena_png=report.arena_png(plan.scenario, plan.ring, m, loop.kill_times, out / "arena.png",
                                                 title) if plots else None,
                      wedged=sorted(loop.wedged),
                      pheromone_png=report.pheromone_png(plan.scenario, plan.ring, m,
                                                         float(plan.robot_values["map_spacing"]), seed,
                                                         out / "pheromone.png") if plots else None,
                      reached={str(k): round(v, 2) for k, v in sorted(loop.reached.items())},
                      controller=plan.controller, controller_errors=controller_errors(out),
                      measurement_rejected=dict(sorted(node.rejected.items())) if node else {},
                      messages_sent=dict(getattr(node, "sent", None) or {}))
    if pattern is not None:
        res.pattern = dict(pattern.summary(), line=pattern.line())
        if plots:
            res.pattern_png = report.pattern_png(pattern, m.samples, res.pattern, out / "pattern.png", title)
    atomic.write_text(out / "result.json", json.dumps(strict_json(asdict(res)), indent=2, allow_nan=False))
    return res


def controller_errors(out: Path) -> list[str]:
    """The plug-in failures the robot processes logged (behaviour/plugin.Guarded), one line each."""
    found: list[str] = []
    for log in sorted((out / "logs").glob("robot*.log")):
        for m in re.finditer(r"controller \S+ failed on robot \d+ at sim [^\n]*?; robot stopped",
                             log.read_text(errors="replace")):
            if m.group(0) not in found:  # the error line, and again in the robot's summary
                found.append(m.group(0))
    return found
