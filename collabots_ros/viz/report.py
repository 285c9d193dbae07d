"""Results people would rather see than read: the paper's relation and a run's series as PNGs, the experiments'
plots, a run's pictures (arena, pheromone, a plug-in's metric) and the launcher's text report."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from collabots_ros.metrics.arrival import censored_median
from collabots_ros.metrics.formation import ORDERING_BINS, PAPER_TABLE1, format_table, ordering_table
from collabots_ros.metrics.trails_report import by_condition
from collabots_ros.viz.figure import save_figure


def paper_points() -> tuple[list[float], list[float]]:
    """Table 1 as points; '>0.40' is drawn at the middle of its bin."""
    xs, ys = [], []
    for (label, v), (_, lo, hi) in zip(PAPER_TABLE1, ORDERING_BINS):
        xs.append(float(label) if label[0] != ">" else (lo + hi) / 2)
        ys.append(v)
    return xs, ys


def plot_series(samples: Sequence, path: Path, title: str = "") -> Path | None:
    """Δ(t) and |V|(t), and |V| against Δ beside the paper's Table 1."""
    if not samples:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [s.t for s in samples]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(t, [s.delta for s in samples], label="ordering factor Δ")
    ax1.plot(t, [s.v_norm for s in samples], label="|V| / v_max")
    ax1.plot(t, [s.speed_norm for s in samples], label="mean speed / v_max", alpha=0.6)
    ax1.set_xlabel("sim time [s]")
    ax1.set_ylim(-0.02, 1.05)
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(title or "run")
    plot_relation(ax2, [(s.delta, s.v_norm) for s in samples])
    return save_figure(fig, path)


def plot_relation(ax, pairs: Sequence[tuple[float, float]], label: str = "measured (bin mean)") -> None:
    px, py = paper_points()
    ax.plot(px, py, "o-", color="k", label="paper, Table 1")
    rows = ordering_table(pairs)
    xs = [x for x, r in zip(px, rows) if r.n]
    ys = [r.mean_v for r in rows if r.n]
    if pairs:
        ax.scatter([d for d, _ in pairs], [v for _, v in pairs], s=4, alpha=0.25, color="tab:blue",
                   label="samples")
    ax.plot(xs, ys, "s-", color="tab:red", label=label)
    ax.set_xlabel("ordering factor Δ")
    ax.set_ylabel("|V| / v_max")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.05)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("|V| against Δ")


def plot_experiment(runs: Sequence[Sequence], study: Sequence[dict], path: Path) -> Path:
    """|V| against Δ over all runs beside Table 1, and the stopping study (time and |V| per desired Δ)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    # as metrics.experiment.table1: not the samples of the clock held at 0 while robots start
    pooled = [s for samples in runs for s in samples if s.t > 0]
    plot_relation(ax1, [(s.delta, s.v_norm) for s in pooled], label=f"|ΣV/N| / v_max, {len(runs)} runs (bin mean)")
    # the other reading of |V|, the mean speed, beside the paper's formula (docs/paper.md, Table 1)
    px, _ = paper_points()
    rows = ordering_table((s.delta, s.speed_norm) for s in pooled)
    ax1.plot([x for x, r in zip(px, rows) if r.n], [r.mean_v for r in rows if r.n], "^--", color="tab:green",
             label="mean speed / v_max (bin mean)")
    ax1.legend(loc="best", fontsize=8)
    xs = [r["target"] for r in study]
    ax2.plot(xs, [r["median_time"] for r in study], "o-", color="tab:blue", label="median time to reach")
    ax2.set_xlabel("desired ordering factor (stopping target)")
    ax2.set_ylabel("sim time [s]", color="tab:blue")
    ax3 = ax2.twinx()
    ax3.plot(xs, [r["median_v"] for r in study], "s--", color="tab:red", label="|V|/v_max when reached")
    ax3.set_ylabel("|V| / v_max", color="tab:red")
    ax2.set_title("stopping at a desired ordering factor")
    return save_figure(fig, path)


def plot_size(runs: dict[int, Sequence[dict]], rows: Sequence, horizon: float, path: Path) -> Path:
    """The swarm-size experiment (metrics/size_report.py): formation time per run against N (a run that did not
    form drawn at the horizon, hollow), the highest ordering factor, and messages per robot per sim s."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from collabots_ros.metrics.size_report import per_robot_rates
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(13, 4.0))
    for n, rs in sorted(runs.items()):
        done = [r["formed_at"] for r in rs if r.get("formed_at") is not None]
        ax1.plot([n] * len(done), done, "o", color="tab:blue", alpha=0.7)
        missed = sum(r.get("formed_at") is None for r in rs)
        if missed:
            ax1.plot([n] * missed, [horizon] * missed, "o", mfc="none", color="tab:red", alpha=0.7)
        ax2.plot([n] * len(rs), [r.get("max_delta", 0.0) for r in rs], "o", color="tab:green", alpha=0.7)
        ax3.plot([n] * len(rs), [per_robot_rates(r)[0] for r in rs], "o", color="tab:purple", alpha=0.7)
    ns = [r.robots for r in rows]
    ax1.plot(ns, [r.formed_at for r in rows], "-", color="tab:blue", label="median (not formed: at the horizon)")
    ax2.plot(ns, [r.max_delta for r in rows], "-", color="tab:green", label="median")
    ax3.plot(ns, [r.messages for r in rows], "-", color="tab:purple", label="median")
    for ax, label in ((ax1, "formation time [sim s]"), (ax2, "highest ordering factor Δ"),
                      (ax3, "swarm messages per robot per sim s")):
        ax.set_xscale("log")
        ax.set_xticks(ns, [str(n) for n in ns])
        ax.minorticks_off()
        ax.set_xlabel("robots")
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize=8)
    ax1.axhline(horizon, color="tab:red", lw=0.8, ls=":")
    ax2.axhline(0.8, color="grey", lw=0.8, ls=":")
    fig.suptitle("swarm size (lockstep; one point per seed)")
    return save_figure(fig, path)


def plot_pattern(samples: Sequence, series: Sequence[tuple[float, float]], path: Path, label: str,
                 threshold: float | None = None, title: str = "") -> Path | None:
    """A plug-in's metric over time (metrics/patterns.py; decision: the fraction favouring the best area)
    beside the ordering factor Δ over time."""
    if not series:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot([t for t, _ in series], [v for _, v in series], label=label)
    if threshold is not None:
        ax1.axhline(threshold, color="grey", linestyle="--", linewidth=1, label=f"threshold {threshold:g}")
    ax1.set_xlabel("sim time [s]")
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(title or label)
    ax2.plot([s.t for s in samples], [s.delta for s in samples], label="ordering factor Δ", color="C1")
    ax2.set_xlabel("sim time [s]")
    ax2.set_ylim(-0.02, 1.05)
    ax2.legend(loc="best", fontsize=8)
    ax2.set_title("ordering factor (the paper's ring)")
    return save_figure(fig, path)


def plot_trails(runs: Sequence[dict], horizon: float, path: Path) -> Path | None:
    """Each run's time until N/2 (o) and all (x) per scenario and condition; the horizon drawn dashed."""
    if not runs:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = by_condition(runs)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(groups) + 2), 4.2))
    for k, ((scenario, condition), rs) in enumerate(groups.items()):
        for j, (key, marker, colour) in enumerate((("half", "o", "tab:blue"), ("all", "x", "tab:red"))):
            ts = [horizon if r[key] is None else r[key] for r in rs]
            xs = [k + (j - 0.5) * 0.25 + 0.03 * (n - len(rs) / 2) for n in range(len(rs))]
            ax.plot(xs, ts, marker, color=colour, ms=6, label=("N/2" if key == "half" else "all") if k == 0 else None)
            med, _ = censored_median([r[key] for r in rs], horizon)
            ax.plot([min(xs) - 0.05, max(xs) + 0.05], [med, med], "-", color=colour, lw=2)
    ax.axhline(horizon, ls="--", color="0.5", lw=1)
    ax.text(len(groups) - 0.5, horizon, " never (horizon)", va="bottom", ha="right", fontsize=7, color="0.4")
    ax.set_xticks(range(len(groups)), [f"{s}\n{c}" for s, c in groups], fontsize=8)
    ax.set_ylabel("sim s until reached the target area")
    ax.set_title("Stigmergic navigation: time until N/2 and all robots reached the target (bars: medians)",
                 fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_ylim(0, horizon * 1.08)
    return save_figure(fig, path)


def run_title(scenario: str, robots: int, seed: int) -> str:
    return f"{scenario}, {robots} robots, seed {seed}"


def arena_png(scenario, ring: float, m, kill_times: list[tuple[int, float]], path: Path, title: str) -> str | None:
    """A run's arena from above: every robot's trajectory, the links, the kills (viz/arena.py)."""
    from collabots_ros.viz.arena import RunTrace, arena_picture
    from collabots_ros.viz.markers import scenario_markers
    trace = RunTrace(m.trajectories, kill_times, m.link_pairs, m.ever_linked)
    png = arena_picture(scenario_markers(scenario, ring), scenario.arena.width, scenario.arena.height, trace, path,
                        title=title)
    return str(png) if png else None


def pheromone_png(scenario, ring: float, m, map_spacing: float, seed: int, path: Path) -> str | None:
    """The union of every deposit the measurement heard, at the end (viz/pheromone_map.py); None: none heard."""
    from collabots_ros.core.topomap import TopologicalMap
    from collabots_ros.viz.markers import scenario_markers
    from collabots_ros.viz.pheromone_map import pheromone_picture
    arena, prm = scenario.arena, m.pheromone.params
    if not len(m.pheromone):
        return None
    topomap = TopologicalMap.grid(0.0, 0.0, arena.width, arena.height, map_spacing)
    png = pheromone_picture(scenario_markers(scenario, ring), arena.width, arena.height, topomap,
                            m.pheromone.as_dict(), prm.tau_min, prm.tau_max, path,
                            title=f"{scenario.name}, seed {seed}: pheromone of every deposit heard, "
                                  f"at {m.sim_time:.0f} s", closings=scenario.events)
    return str(png)


def pattern_png(pattern, samples: Sequence, summary: dict, path: Path, title: str) -> str | None:
    """A plug-in's metric (metrics/patterns.PatternMeter, its summary) beside the ordering factor, over time."""
    what = summary["what"] + (f" [{summary['unit']}]" if summary["unit"] else "")
    if pattern.metric == "decision":
        what = "fraction favouring the best target area"
    png = plot_pattern(samples, pattern.series, path, what,
                       None if pattern.metric == "decision" else summary["threshold"],
                       title=f"{title}: {pattern.metric}")
    return str(png) if png else None


def text_report(res, samples) -> str:
    """The launcher's last lines: when the perimeter formed, the ordering table beside Table 1, the files."""
    lines = []
    if res.formed:
        lines.append(f"perimeter formed at sim {res.formed_at:.1f} s (first robot on the target area at "
                     f"{res.first_on_target:.1f} s)" if res.first_on_target is not None else
                     f"perimeter formed at sim {res.formed_at:.1f} s")
    else:
        lines.append(f"perimeter NOT formed within {res.sim_time:.1f} sim s (best ordering factor "
                     f"{res.max_delta:.2f})")
    lines.append(f"run: {res.sim_time:.1f} sim s in {res.wall_time:.1f} wall s")
    if samples:
        lines.append("ordering factor against |V| (|V| as a fraction of v_max, as the paper's scale):")
        lines.append(format_table(ordering_table((s.delta, s.v_norm) for s in samples)))
    lines.append(f"series: {res.series_csv}")
    for label, path in (("plot:   ", res.plot_png), ("arena:  ", res.arena_png), ("pheromone map: ", res.pheromone_png),
                        ("bag:    ", res.bag)):
        if path:
            lines.append(f"{label}{path}")
    if res.died:
        lines.append("died unexpectedly: " + ", ".join(res.died))
    if res.pattern:
        lines.append(f"{res.controller}: {res.pattern['line']}")
    if res.pattern_png:
        lines.append(f"pattern: {res.pattern_png}")
    for e in res.controller_errors:
        lines.append(f"failed: {e}")
    if res.wedged:
        lines.append("wedged (process alive, no RobotState): robots " + ", ".join(map(str, res.wedged)))
    return "\n".join(lines)
