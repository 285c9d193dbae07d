"""The pheromone map: pheromone strengths over the topological map's links, top-down (matplotlib).

Drawn from a table's levels (core/pheromone.py, PheromoneTable.as_dict) on the scene of the run
(viz/arena.py); links at the floor tau_min are left out, the rest coloured and widened by tau.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from collabots_ros.core.topomap import Edge, TopologicalMap
from collabots_ros.viz.arena import draw_markers, scene_axes


def trail_segments(topomap: TopologicalMap, levels: Mapping[Edge, float], tau_min: float
                   ) -> tuple[list[tuple[tuple[float, float], tuple[float, float]]], list[float]]:
    """(segment, tau) of every link above the floor, weakest first (the strong ones are drawn on top)."""
    items = sorted(((tau, e) for e, tau in levels.items() if tau > tau_min), key=lambda te: te[0])
    return ([(topomap.position(e[0]), topomap.position(e[1])) for _, e in items], [tau for tau, _ in items])


def pheromone_picture(scene_markers: Sequence, width_m: float, height_m: float, topomap: TopologicalMap,
                      levels: Mapping[Edge, float], tau_min: float, tau_max: float, path: Path,
                      title: str = "", closings: Sequence = ()) -> Path:
    """The pheromone levels of one table on the run's scene; closings (scenario events) hatched."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Rectangle

    from collabots_ros.viz.figure import save_figure

    fig, ax = scene_axes(width_m, height_m)
    draw_markers(ax, scene_markers)
    xs = [pl.x for pl in topomap.places]
    ys = [pl.y for pl in topomap.places]
    ax.plot(xs, ys, ".", color="0.8", ms=2, zorder=2)
    segs, taus = trail_segments(topomap, levels, tau_min)
    if segs:
        lc = LineCollection(segs, array=taus, cmap="viridis", linewidths=[1.0 + 4.0 * t / tau_max for t in taus],
                            zorder=7, capstyle="round")
        lc.set_clim(tau_min, tau_max)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, shrink=0.8, label="tau (pheromone)")
    for ev in closings:
        ob = ev.obstacle
        if ob.shape == "box":
            ax.add_patch(Rectangle((ob.center[0] - ob.size[0] / 2, ob.center[1] - ob.size[1] / 2), ob.size[0],
                                   ob.size[1], fill=False, hatch="///", ec="crimson", zorder=8,
                                   label=f"closes at {ev.at:g} s"))
    if closings:
        ax.legend(loc="upper left", fontsize=7)
    ax.set_title(title or f"pheromone ({len(segs)} links above the floor)", fontsize=10)
    return save_figure(fig, path)
