"""`collabots bag render FILE [-o out.gif|out.mp4] [--fps N] [--start S] [--end S]`: a bag's run as an animation.

Frames come from /world/ground_truth (one per sample, or one per --step sim seconds), robots' colours
from the layers on /swarm/pose; links from /world/status (else the robots' own reports). The scene
(arena, obstacles, zones, target, ring) and the pheromone come from the bag's /swarm/markers when it
has them, else from --scenario. GIF through Pillow (one shared palette keeps it small), MP4 through
imageio-ffmpeg's ffmpeg.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

GROUND_TRUTH = "/world/ground_truth"
POSE = "/swarm/pose"
STATUS = "/world/status"
MARKERS = "/swarm/markers"
TAIL = 4.0  # s of trail drawn behind each robot
OVERLAYS = ("pheromone", "chirps")  # live marker namespaces of the bag drawn in each frame


class RenderError(Exception):
    """One line for the user."""


@dataclass
class Frame:
    t: float
    robots: dict[int, tuple[float, float, float]]  # id -> x, y, yaw
    layers: dict[int, int]
    links: list[tuple[int, int]]
    overlays: tuple = ()  # the latest pheromone and chirp-relay LINE_LIST markers of the bag


@dataclass
class BagRun:
    frames: list[Frame] = field(default_factory=list)
    scene: list = field(default_factory=list)  # static markers (first full set in the bag)
    history: dict[int, list[tuple[float, float, float, int]]] = field(default_factory=dict)  # id -> t, x, y, layer
    unverified: int = 0  # RobotStates not drawn: they failed the swarm key


def _stamp(h) -> float:
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def read_run(path: str, start: float = 0.0, end: float = float("inf"), step: float = 0.0,
             swarm_key=None) -> BagRun:
    """Frames of the bag's run between sim times start and end; RenderError if it cannot be drawn.
    swarm_key (the robots' SwarmKey): RobotStates whose tag does not verify, or that do not follow their
    sender's last one, are not drawn (counted in run.unverified)."""
    from rclpy.serialization import deserialize_message

    from collabots_ros.trust.signing import auth_reject_reason
    from collabots_ros.trust.swarm_key import Freshness
    fresh = Freshness(window=math.inf)  # a bag is read after the fact: no clock to be fresh against

    from collabots_ros.bag.reader import BagError, BagReader
    from collabots_ros.bag.schema import MissingTypeError, import_message_type
    from collabots_ros.viz.markers import STATIC_NAMESPACES

    try:
        reader = BagReader(path)
    except (BagError, OSError) as e:
        raise RenderError(str(e)) from None
    topics = {name: t.type for name, t in reader.topics.items() if t.message_count}
    if topics.get(GROUND_TRUTH) != "collabots_msgs/msg/SwarmGroundTruth":
        raise RenderError(f"{path}: no {GROUND_TRUTH} (collabots_msgs/msg/SwarmGroundTruth) in this bag; "
                          f"it has {', '.join(sorted(topics)) or 'no topics'}")
    wanted = [t for t in (GROUND_TRUTH, POSE, STATUS, MARKERS) if t in topics]
    try:
        types = {t: import_message_type(topics[t]) for t in wanted}
    except MissingTypeError as e:
        raise RenderError(f"{path}: {e}") from None
    run = BagRun()
    layers: dict[int, int] = {}
    pose_links: dict[int, tuple[int, ...]] = {}
    world_links: list[tuple[int, int]] | None = None
    overlays: dict[str, object] = {}
    next_t = None
    try:
        for bm in reader.messages(wanted, publish_times=False):
            msg = deserialize_message(bm.data, types[bm.topic])
            if bm.topic == POSE:
                if (reason := auth_reject_reason(swarm_key, fresh, msg, 0.0)) is not None:
                    run.unverified += bool(reason)  # "": the same state again, not a forgery
                    continue
                layers[msg.robot_id] = msg.layer
                pose_links[msg.robot_id] = tuple(msg.links)
            elif bm.topic == STATUS:
                world_links = sorted((min(a, b), max(a, b)) for a, b in zip(msg.links_a, msg.links_b))
            elif bm.topic == MARKERS:
                if not run.scene and any(m.ns == "arena" for m in msg.markers):
                    run.scene = [m for m in msg.markers if m.ns in STATIC_NAMESPACES]
                for m in msg.markers:
                    if m.ns in OVERLAYS:
                        overlays[m.ns] = m
            else:
                t = _stamp(msg.header)
                robots = {int(r): (x, y, yaw) for r, x, y, yaw in zip(msg.robot_ids, msg.x, msg.y, msg.yaw)}
                for r, (x, y, _) in robots.items():
                    run.history.setdefault(r, []).append((t, x, y, layers.get(r, -1)))
                if t < start or t > end or (next_t is not None and t < next_t - 1e-9):
                    continue
                next_t = t + step
                links = world_links if world_links is not None else sorted(
                    {(min(i, j), max(i, j)) for i, js in pose_links.items() for j in js})
                run.frames.append(Frame(t, robots, dict(layers), links, tuple(overlays.values())))
    except BagError as e:
        raise RenderError(str(e)) from None
    if not run.frames:
        raise RenderError(f"{path}: no ground-truth samples between sim {start:g} s and {end:g} s")
    return run


class Animator:
    """One matplotlib figure, redrawn per frame: robots, heading ticks, trails, links, pheromone."""

    def __init__(self, run: BagRun, extent: tuple[float, float], width_px: int, title: str):
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib.collections import LineCollection

        from collabots_ros.viz.arena import draw_markers, layer_legend, scene_axes
        self.run = run
        inches = width_px / 100.0
        self.fig, self.ax = scene_axes(extent[0], extent[1], inches=inches)
        self.fig.set_dpi(100)
        draw_markers(self.ax, run.scene)
        layer_legend(self.ax)
        self.title = title
        self.trails = LineCollection([], linewidths=1.5, alpha=0.9, zorder=8)
        self.links = LineCollection([], colors="k", linewidths=2.5, zorder=12)
        self.ax.add_collection(self.trails)
        self.ax.add_collection(self.links)
        (self.heads,) = self.ax.plot([], [], color="k", lw=1.2, zorder=11)
        self.bodies = self.ax.scatter([], [], s=36, edgecolors="k", linewidths=0.6, zorder=10)
        self.overlay_artists: list = []
        self._overlays_drawn: tuple = ()
        self.fig.tight_layout()

    def draw(self, f: Frame):
        import numpy as np

        from collabots_ros.viz import palette
        from collabots_ros.viz.arena import draw_markers, trajectory_segments
        ids = sorted(f.robots)
        xy = np.array([f.robots[i][:2] for i in ids]) if ids else np.zeros((0, 2))
        self.bodies.set_offsets(xy)
        self.bodies.set_facecolors([palette.layer_colour(f.layers.get(i)) for i in ids])
        hx, hy = [], []
        for i in ids:
            x, y, yaw = f.robots[i]
            hx += [x, x + 0.15 * np.cos(yaw), np.nan]
            hy += [y, y + 0.15 * np.sin(yaw), np.nan]
        self.heads.set_data(hx, hy)
        segs, cols = [], []
        for i in ids:
            tail = [s for s in self.run.history.get(i, ()) if f.t - TAIL <= s[0] <= f.t]
            s, c = trajectory_segments(tail)
            segs += s
            cols += c
        self.trails.set_segments(segs)
        self.trails.set_colors(cols)
        self.links.set_segments([(f.robots[i][:2], f.robots[j][:2]) for i, j in f.links
                                 if i in f.robots and j in f.robots])
        if [id(m) for m in f.overlays] != [id(m) for m in self._overlays_drawn]:  # new markers arrived
            for a in self.overlay_artists:
                a.remove()
            self.overlay_artists = draw_markers(self.ax, f.overlays)
            self._overlays_drawn = f.overlays
        self.ax.set_title(f"{self.title}  sim {f.t:6.1f} s", fontsize=9)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()


def extent_of(run: BagRun) -> tuple[float, float]:
    for m in run.scene:
        if m.ns == "arena" and m.points:
            return max(p.x for p in m.points), max(p.y for p in m.points)
    xs = [s[1] for h in run.history.values() for s in h] or [1.0]
    ys = [s[2] for h in run.history.values() for s in h] or [1.0]
    return max(max(xs), 1.0) + 0.2, max(max(ys), 1.0) + 0.2


def check_output(out: Path) -> None:
    """RenderError unless `out` can be written: not a directory, under a directory this user can write to."""
    if out.is_dir():
        raise RenderError(f"-o {out}: is a directory (give a file name ending in .gif or .mp4)")
    near = out.parent
    while not near.exists() and near != near.parent:
        near = near.parent
    if not near.is_dir():
        raise RenderError(f"-o {out}: {near} is not a directory")
    if not os.access(near, os.W_OK | os.X_OK):
        raise RenderError(f"-o {out}: {near} is not writable")


def write_animation(frames, out: Path, fps: float, n: int, progress: bool = True) -> None:
    """The frames as out (.gif or .mp4), written whole or not at all (collabots_ros/atomic.py)."""
    from collabots_ros.atomic import atomic_path
    with atomic_path(out) as tmp:
        _write_animation(frames, out, tmp, fps, n, progress)


def _write_animation(frames, out: Path, tmp: Path, fps: float, n: int, progress: bool) -> None:
    from tqdm import tqdm
    bar = tqdm(frames, total=n, unit="frame", desc=f"render {out.name}", disable=not progress, file=sys.stderr)
    if out.suffix.lower() == ".mp4":
        import imageio_ffmpeg
        writer = None
        for img in bar:
            if writer is None:
                h, w = img.shape[:2]
                writer = imageio_ffmpeg.write_frames(str(tmp), (w - w % 2, h - h % 2), fps=fps,
                                                     macro_block_size=2, quality=6)
                writer.send(None)
            writer.send(img[: img.shape[0] - img.shape[0] % 2, : img.shape[1] - img.shape[1] % 2].tobytes())
        if writer is not None:
            writer.close()
        return
    from PIL import Image
    images = []
    palette_img = None
    for img in bar:
        im = Image.fromarray(img)
        if palette_img is None:
            # one palette for every frame (no flicker, small file): the first frame plus every colour
            # the frames may use later (layers, chirps, pheromone) at the alphas they are drawn with
            palette_img = _with_swatch(im).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        images.append(im.quantize(palette=palette_img, dither=Image.Dither.NONE))
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0,
                   optimize=False, disposal=1)


def _with_swatch(im):
    import numpy as np
    from PIL import Image

    from collabots_ros.viz import palette
    base = [*palette.LAYER_COLOURS, *palette.CHIRP_COLOURS, palette.UNKNOWN_LAYER, palette.LINK,
            *(palette.pheromone_colour(s / 4) for s in range(5))]
    cells = []
    for r, g, b, _ in base:
        for alpha in (0.3, 0.6, 0.8, 1.0):
            cells.append([255 * (1 - alpha + alpha * c) for c in (r, g, b)])
    swatch = np.repeat(np.array(cells, dtype=np.uint8)[None, :, :], 8, axis=0).repeat(4, axis=1)
    w, h = im.size
    out = Image.new("RGB", (max(w, swatch.shape[1]), h + swatch.shape[0]), "white")
    out.paste(im, (0, 0))
    out.paste(Image.fromarray(swatch), (0, h))
    return out


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="collabots bag render",
                                 description="Animate a bag's run (ground truth and robots' layers).")
    ap.add_argument("bag", help="an .mcap file or a bag directory")
    ap.add_argument("-o", "--output", default=None, help="out.gif or out.mp4 [out/<bag name>.gif]")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per second of the animation [10]")
    ap.add_argument("--start", type=float, default=0.0, help="first sim second [0]")
    ap.add_argument("--end", type=float, default=float("inf"), help="last sim second [the bag's end]")
    ap.add_argument("--step", type=float, default=0.0,
                    help="sim s between frames; 0 = every ground-truth sample [0]")
    ap.add_argument("--width", type=int, default=640, help="frame width in pixels [640]")
    ap.add_argument("--scenario", default=None,
                    help="draw this scenario's arena if the bag has no /swarm/markers (name or path)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--swarm-key-file", default=None, metavar="FILE",
                    help="the robots' swarm key: draw only RobotStates that verify (docs/security.md)")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        a = parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    try:
        if not a.fps > 0 or a.fps > 100:
            raise RenderError(f"--fps must be in (0, 100] (got {a.fps:g})")
        if a.end <= a.start:
            raise RenderError(f"--end ({a.end:g}) must be after --start ({a.start:g})")
        if a.step < 0 or not 64 <= a.width <= 4096:
            raise RenderError("--step must be >= 0 and --width in 64..4096")
        out = Path(a.output) if a.output else Path("out") / (Path(a.bag).stem + ".gif")
        if out.suffix.lower() not in (".gif", ".mp4"):
            raise RenderError(f"-o {out}: the output must end in .gif or .mp4")
        if not Path(a.bag).exists():
            raise RenderError(f"{a.bag}: no such file or directory")
        check_output(out)  # before the bag is read: a bad -o is told at once
        key = None
        if a.swarm_key_file:
            from collabots_ros.trust.swarm_key import SwarmKey, SwarmKeyError
            try:
                key = SwarmKey.from_file(a.swarm_key_file)
            except SwarmKeyError as e:
                raise RenderError(str(e)) from None
        run = read_run(a.bag, a.start, a.end, a.step, swarm_key=key)
        if not run.scene and a.scenario:
            run.scene = _scenario_scene(a.scenario)
        anim = Animator(run, extent_of(run), a.width, Path(a.bag).name)
        try:
            write_animation((anim.draw(f) for f in run.frames), out, a.fps, len(run.frames), progress=not a.quiet)
        except OSError as e:
            raise RenderError(f"-o {out}: cannot write it ({e.strerror or e})") from None
    except RenderError as e:
        print(f"collabots bag render: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("collabots bag render: interrupted; no animation written", file=sys.stderr)
        return 130
    f0, f1 = run.frames[0].t, run.frames[-1].t
    print(f"{out}: {len(run.frames)} frames, sim {f0:.1f}-{f1:.1f} s, {a.fps:g} fps, "
          f"{out.stat().st_size / 1e6:.2f} MB" + (f"; {run.unverified} RobotStates not drawn (they fail the swarm "
                                                   f"key)" if key is not None else ""))
    return 0


def _scenario_scene(name: str) -> list:
    from collabots_ros.config_paths import find_scenario
    from collabots_ros.sim.scenario import ScenarioError, load_scenario
    from collabots_ros.viz.markers import ring_radius, scenario_markers
    try:
        sc = load_scenario(find_scenario(name))
    except (ScenarioError, FileNotFoundError) as e:
        raise RenderError(str(e)) from None
    return scenario_markers(sc, ring_radius(sc, 0.08, 0.3))


if __name__ == "__main__":
    sys.exit(main())
