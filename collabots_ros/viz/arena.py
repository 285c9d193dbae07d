"""Top-down pictures (matplotlib): the scene drawn from its markers, and a run's arena picture.

The scene is drawn from visualization_msgs/Marker objects, built from the scenario (a live run) or read
back from a bag's /swarm/markers (bag render), so the picture, the animation and RViz/Foxglove agree.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from collabots_ros.viz import palette

# marker type ids (visualization_msgs/Marker), kept here so that drawing needs no message import
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST = 0, 1, 2, 3, 4, 5
ADD = 0
Z_ORDER = {"zones": 1, "targets": 2, "pheromone": 3, "arena": 4, "ring": 5, "obstacles": 6, "comm_range": 7,
           "links": 8, "chirps": 9, "robots": 10, "headings": 11}


def _rgba(c) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def draw_markers(ax, markers: Iterable) -> list:
    """Draw ADD markers (lines, cubes, cylinders, arrows) top-down; returns the artists made."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Ellipse, FancyArrow, Rectangle
    from matplotlib.transforms import Affine2D

    artists = []
    for m in markers:
        if m.action != ADD:
            continue
        z = Z_ORDER.get(m.ns, 5)
        c = _rgba(m.color)
        p = m.pose.position
        lw = max(0.6, 40 * m.scale.x)  # metres of line width to points, roughly, at the usual figure size
        if m.type == LINE_STRIP and m.points:
            (a,) = ax.plot([q.x for q in m.points], [q.y for q in m.points], color=c, lw=lw, zorder=z)
            artists.append(a)
        elif m.type == LINE_LIST and len(m.points) >= 2:
            segs = [((m.points[k].x, m.points[k].y), (m.points[k + 1].x, m.points[k + 1].y))
                    for k in range(0, len(m.points) - 1, 2)]
            cols = [_rgba(m.colors[k]) for k in range(0, len(m.colors) - 1, 2)] if m.colors else [c]
            lc = LineCollection(segs, colors=cols, linewidths=lw, zorder=z, capstyle="round")
            ax.add_collection(lc)
            artists.append(lc)
        elif m.type == CUBE:
            rect = Rectangle((p.x - m.scale.x / 2, p.y - m.scale.y / 2), m.scale.x, m.scale.y, color=c, zorder=z,
                             lw=0)
            rect.set_transform(Affine2D().rotate_around(p.x, p.y, _yaw(m.pose.orientation)) + ax.transData)
            ax.add_patch(rect)
            artists.append(rect)
        elif m.type in (CYLINDER, SPHERE):
            e = Ellipse((p.x, p.y), m.scale.x, m.scale.y, color=c, zorder=z, lw=0)
            ax.add_patch(e)
            artists.append(e)
        elif m.type == ARROW and len(m.points) == 2:
            a, b = m.points
            arrow = FancyArrow(a.x, a.y, b.x - a.x, b.y - a.y, width=m.scale.x, head_width=m.scale.y,
                               head_length=m.scale.z, length_includes_head=True, color=c, zorder=z, lw=0)
            ax.add_patch(arrow)
            artists.append(arrow)
    return artists


def scene_axes(width_m: float, height_m: float, inches: float = 7.0):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    aspect = height_m / width_m if width_m > 0 else 1.0
    fig, ax = plt.subplots(figsize=(inches, inches * aspect + 0.6))
    pad = 0.05 * max(width_m, height_m)
    ax.set_xlim(-pad, width_m + pad)
    ax.set_ylim(-pad, height_m + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return fig, ax


def layer_legend(ax, extra: Sequence = ()) -> None:
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=c, lw=3, label=n) for n, c in zip(palette.LAYER_NAMES, palette.LAYER_COLOURS)]
    ax.legend(handles=[*handles, *extra], loc="upper left", fontsize=7, framealpha=0.8, ncol=2)


@dataclass
class RunTrace:
    """What a run leaves for its picture: per robot (t, x, y, layer) samples, kills and links."""
    trajectories: dict[int, list[tuple[float, float, float, int]]] = field(default_factory=dict)
    kills: list[tuple[int, float]] = field(default_factory=list)  # (robot id, sim time)
    links: list[tuple[int, int]] = field(default_factory=list)    # physical links at the end
    ever_linked: set[tuple[int, int]] = field(default_factory=set)

    def position_at(self, rid: int, t: float) -> tuple[float, float] | None:
        best = None
        for s in self.trajectories.get(rid, ()):
            if s[0] > t:
                break
            best = (s[1], s[2])
        return best


def trajectory_segments(samples: Sequence[tuple[float, float, float, int]]):
    """Consecutive (x, y) pairs of one robot, each coloured by the layer at its start."""
    segs, cols = [], []
    for a, b in itertools.pairwise(samples):
        segs.append(((a[1], a[2]), (b[1], b[2])))
        cols.append(palette.layer_colour(a[3]))
    return segs, cols


def arena_picture(scene_markers: Sequence, width_m: float, height_m: float, trace: RunTrace, path: Path,
                  title: str = "") -> Path | None:
    """The run from above: scene, trajectories coloured by layer over time, start (o), end (filled),
    kills (x) and the physical links at the end."""
    if not trace.trajectories:
        return None
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    from collabots_ros.viz.figure import save_figure

    fig, ax = scene_axes(width_m, height_m)
    draw_markers(ax, scene_markers)
    segs, cols = [], []
    for rid, samples in sorted(trace.trajectories.items()):
        s, c = trajectory_segments(samples)
        segs += s
        cols += c
    ax.add_collection(LineCollection(segs, colors=cols, linewidths=1.2, alpha=0.8, zorder=8))
    for rid, samples in sorted(trace.trajectories.items()):
        _t0, x0, y0, _ = samples[0]
        _t1, x1, y1, layer = samples[-1]
        ax.plot(x0, y0, "o", mfc="white", mec="k", ms=5, zorder=10)
        ax.plot(x1, y1, "o", color=palette.layer_colour(layer), mec="k", ms=7, zorder=11)
        ax.annotate(str(rid), (x1, y1), xytext=(4, 4), textcoords="offset points", fontsize=6, zorder=12)
    end = {rid: (s[-1][1], s[-1][2]) for rid, s in trace.trajectories.items() if s}
    for i, j in trace.links:
        if i in end and j in end:
            ax.plot([end[i][0], end[j][0]], [end[i][1], end[j][1]], color=palette.LINK, lw=2.5, zorder=12)
    for rid, t in trace.kills:
        at = trace.position_at(rid, t)
        if at is not None:
            ax.plot(*at, "x", color=palette.KILLED, ms=11, mew=2.5, zorder=13)
    extra = [Line2D([], [], ls="", marker="o", mfc="white", mec="k", label="start"),
             Line2D([], [], ls="", marker="o", color="0.5", mec="k", label="end (layer)"),
             Line2D([], [], ls="", marker="x", color="k", mew=2, label="killed"),
             Line2D([], [], color=palette.LINK, lw=2.5, label=f"link ({len(trace.ever_linked)} ever)")]
    layer_legend(ax, extra)
    ax.set_title(title or "arena", fontsize=10)
    return save_figure(fig, path)
