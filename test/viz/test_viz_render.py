"""`collabots bag render` on small bags written here with the project's BagWriter; the markers in them
decode with rosbags (an independent reader); the arena picture of a run."""
from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from collabots_msgs.msg import RobotState, SwarmGroundTruth, WorldStatus
from PIL import Image
from rclpy.serialization import serialize_message
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from collabots_ros.bag.writer import BagWriter
from collabots_ros.cli import main as cli_main
from collabots_ros.config_paths import find_scenario
from collabots_ros.metrics.measurement import Measurement, Topology
from collabots_ros.sim.scenario import load_scenario
from collabots_ros.viz.arena import RunTrace, arena_picture
from collabots_ros.viz.markers import (
    Look,
    MarkerSchedule,
    SwarmMarkers,
    scenario_markers,
)
from collabots_ros.viz.render import main as render_main
from collabots_ros.viz.render import read_run
from collabots_ros.viz.swarm_view import SwarmView

T0 = 1_800_000_000_000_000_000  # ns, the bag's wall clock at sim time 0
N, RATE, SECONDS = 4, 5.0, 6.0


def sim_stamp(t: float) -> Time:
    return Time(sec=int(t), nanosec=round((t - int(t)) * 1e9) % 1_000_000_000)


def positions(t: float) -> list[tuple[float, float, float]]:
    """Robots closing in on a ring of radius 0.9 around (4.6, 4.6), as the default scenario's perimeter."""
    r = 0.9 + 2.0 * max(0.0, 1 - t / SECONDS)
    return [(4.6 + r * math.cos(2 * math.pi * k / N + 0.1 * t), 4.6 + r * math.sin(2 * math.pi * k / N + 0.1 * t),
             2 * math.pi * k / N + 0.1 * t + math.pi / 2) for k in range(N)]


def write_bag(path: Path, with_markers: bool = True, with_truth: bool = True) -> Path:
    sc = load_scenario(find_scenario("default"))
    drawing = SwarmMarkers(sc, 0.88, Look(), MarkerSchedule())
    view = SwarmView(6.0, 6.0)
    with BagWriter(path) as w:
        if with_truth:
            w.add_topic("/world/ground_truth", "collabots_msgs/msg/SwarmGroundTruth")
        w.add_topic("/swarm/pose", "collabots_msgs/msg/RobotState")
        w.add_topic("/world/status", "collabots_msgs/msg/WorldStatus")
        if with_markers:
            w.add_topic("/swarm/markers", "visualization_msgs/msg/MarkerArray")
        for k in range(int(SECONDS * RATE) + 1):
            t = k / RATE
            ns = T0 + int(t * 1e9)
            pos = positions(t)
            for rid in range(N):
                layer = RobotState.LAYER_CONGREGATE if t < SECONDS / 2 else RobotState.LAYER_PERIMETER
                links = [1] if rid == 0 and t > 4 else []
                w.write("/swarm/pose", serialize_message(RobotState(
                    header=Header(stamp=sim_stamp(t), frame_id="world"), robot_id=rid, x=pos[rid][0],
                    y=pos[rid][1], layer=layer, links=links)), ns)
            if k % 5 == 0:
                w.write("/world/status", serialize_message(WorldStatus(
                    header=Header(stamp=sim_stamp(t)), sim_time=t, links_a=[0] if t > 4 else [],
                    links_b=[1] if t > 4 else [])), ns + 1)
            truth = SwarmGroundTruth(header=Header(stamp=sim_stamp(t), frame_id="world"), robot_ids=list(range(N)),
                                     x=[p[0] for p in pos], y=[p[1] for p in pos], yaw=[p[2] for p in pos],
                                     vx=[0.0] * N, vy=[0.0] * N)
            if with_truth:
                w.write("/world/ground_truth", serialize_message(truth), ns + 2)
            if with_markers:
                view.update_truth(t, truth.robot_ids, truth.x, truth.y, truth.yaw)
                for rid in range(N):
                    view.update_pose(rid, RobotState.LAYER_PERIMETER, [])
                frame = drawing.frame(view)
                if frame:
                    w.write("/swarm/markers", serialize_message(MarkerArray(markers=frame)), ns + 3)
    return path


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp("bags") / "small.mcap")


def test_read_run_takes_frames_layers_links_and_scene_from_the_bag(small_bag):
    run = read_run(str(small_bag))
    assert len(run.frames) == int(SECONDS * RATE) + 1
    assert {m.ns for m in run.scene} == {"arena", "obstacles", "targets", "ring"}
    first, last = run.frames[0], run.frames[-1]
    assert last.t == pytest.approx(SECONDS)
    assert set(last.robots) == set(range(N))
    assert last.layers == {rid: RobotState.LAYER_PERIMETER for rid in range(N)}
    assert first.links == [] and last.links == [(0, 1)]
    assert {m.ns for m in last.overlays} == {"pheromone", "chirps"}  # DELETEs here: nothing laid, no call
    part = read_run(str(small_bag), start=2.0, end=4.0, step=1.0)
    assert [f.t for f in part.frames] == pytest.approx([2.0, 3.0, 4.0])


def test_render_writes_a_gif_with_one_frame_per_step(small_bag, tmp_path, capsys):
    out = tmp_path / "run.gif"
    assert cli_main(["bag", "render", str(small_bag), "-o", str(out), "--fps", "5", "--step", "0.4",
                     "--width", "240"]) == 0
    im = Image.open(out)
    assert im.size[0] == 240
    assert im.n_frames == 16  # sim 0, 0.4, ... 6.0: the robots move in each, so none is merged
    assert im.info["duration"] == 200
    assert "16 frames, sim 0.0-6.0 s" in capsys.readouterr().out
    # the robots end on the ring: the last frame differs from the first
    im.seek(0)
    a = im.convert("RGB").tobytes()
    im.seek(im.n_frames - 1)
    assert im.convert("RGB").tobytes() != a


def test_render_writes_an_mp4(small_bag, tmp_path):
    out = tmp_path / "run.mp4"
    assert render_main([str(small_bag), "-o", str(out), "--end", "2", "--width", "240", "--quiet"]) == 0
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp" and out.stat().st_size > 1000


def test_render_without_markers_draws_the_scenario_given(tmp_path):
    bag = write_bag(tmp_path / "bare.mcap", with_markers=False)
    assert read_run(str(bag)).scene == []
    out = tmp_path / "bare.gif"
    assert render_main([str(bag), "-o", str(out), "--scenario", "default", "--quiet", "--width", "200",
                        "--end", "1"]) == 0
    assert out.stat().st_size > 0


@pytest.mark.parametrize("args,needle", [
    (["{nogt}"], "no /world/ground_truth"),
    (["{bag}", "--start", "50"], "no ground-truth samples between sim 50 s"),
    (["{bag}", "-o", "x.avi"], "must end in .gif or .mp4"),
    (["{bag}", "--fps", "0"], "--fps must be in"),
    (["{missing}"], "no such file"),
    (["{junk}"], "junk.mcap"),
    # -o into a place that cannot take it: a directory, under a file, a directory nobody may write to
    (["{bag}", "-o", "{tmp}/adir.gif"], "is a directory"),
    (["{bag}", "-o", "{tmp}/afile/x.gif"], "afile is not a directory"),
    (["{bag}", "-o", "{tmp}/afile/deeper/x.gif"], "afile is not a directory"),
    (["{bag}", "-o", "/proc/x.gif"], "-o /proc/x.gif: cannot write it"),
    (["{bag}", "-o", "{tmp}/ro/x.gif"], "ro"),
])
def test_user_errors_are_one_line_and_exit_2(small_bag, tmp_path, capsys, args, needle):
    if "{tmp}/ro/x.gif" in args and os.geteuid() == 0:
        pytest.skip("root writes into a mode 555 directory (the /proc case covers it)")
    nogt = write_bag(tmp_path / "nogt.mcap", with_truth=False, with_markers=False)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag at all")
    (tmp_path / "adir.gif").mkdir()
    (tmp_path / "afile").write_text("a file")
    (tmp_path / "ro").mkdir(mode=0o555)
    names = {"bag": small_bag, "nogt": nogt, "missing": tmp_path / "missing.mcap", "junk": junk, "tmp": tmp_path}
    argv = [a.format(**names) for a in args]
    try:
        assert render_main(argv + ["-o", str(tmp_path / "o.gif")] if "-o" not in argv else argv) == 2
    finally:
        (tmp_path / "ro").chmod(0o755)
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert sorted(p.name for p in (tmp_path / "ro").iterdir()) == []  # nothing written, not even half


def test_markers_decode_with_rosbags(small_bag):
    from rosbags.highlevel import AnyReader
    with AnyReader([small_bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/swarm/markers"]
        assert conns and conns[0].msgtype == "visualization_msgs/msg/MarkerArray"
        arrays = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    assert len(arrays) == int(SECONDS * RATE) + 1
    ns = {m.ns for a in arrays for m in a.markers}
    assert ns >= {"arena", "obstacles", "targets", "ring", "robots", "headings", "links", "chirps", "pheromone"}
    body = next(m for m in arrays[-1].markers if m.ns == "robots" and m.id == 0)
    assert body.header.frame_id == "world" and body.pose.position.x == pytest.approx(positions(SECONDS)[0][0])


def test_arena_picture_of_a_measured_run(tmp_path):
    sc = load_scenario(find_scenario("default"))
    m = Measurement(Topology(4.6, 4.6, 0.88, 0.1, 0.5, 0.2))
    for k in range(31):
        t = k / RATE
        m.layers = {rid: (1 if t < 3 else 4) for rid in range(N)}
        m.trace(t, {rid: p[:2] for rid, p in enumerate(positions(t))} | ({9: (math.nan, 1.0)} if k == 3 else {}))
    assert set(m.trajectories) == set(range(N))  # the NaN sample of robot 9 is not kept
    assert [s[3] for s in m.trajectories[0][14:17]] == [1, 4, 4]
    trace = RunTrace(m.trajectories, kills=[(2, 3.0)], links=[(0, 1)], ever_linked={(0, 1)})
    assert trace.position_at(2, 3.0) == pytest.approx(positions(3.0)[2][:2])
    png = arena_picture(scenario_markers(sc, 0.88), 6.0, 6.0, trace, tmp_path / "arena.png", title="test")
    im = Image.open(png)
    assert im.size[0] > 500
    assert arena_picture([], 6.0, 6.0, RunTrace(), tmp_path / "none.png") is None


def test_render_with_the_swarm_key_draws_only_what_verifies(tmp_path):
    """A bag holding the robots' signed states and, interleaved, unsigned forgeries of robot 2 (layer 6):
    with the key file the forgeries are not drawn and are counted; without it they are drawn."""
    from collabots_ros.trust import signing
    from collabots_ros.trust.swarm_key import SwarmKey
    key_file = tmp_path / "swarm.key"
    key_file.write_text("the swarm key of this test, 40 characters\n")
    key = SwarmKey.from_file(key_file)
    bag = tmp_path / "keyed.mcap"
    forged = 0
    with BagWriter(bag) as w:
        w.add_topic("/world/ground_truth", "collabots_msgs/msg/SwarmGroundTruth")
        w.add_topic("/swarm/pose", "collabots_msgs/msg/RobotState")
        for k in range(11):
            t, ns = k / RATE, T0 + int(k / RATE * 1e9)
            pos = positions(t)
            for rid in range(N):
                w.write("/swarm/pose", serialize_message(signing.sign(key, RobotState(
                    header=Header(stamp=sim_stamp(t), frame_id="world"), robot_id=rid, x=pos[rid][0],
                    y=pos[rid][1], layer=RobotState.LAYER_PERIMETER))), ns)
            w.write("/swarm/pose", serialize_message(RobotState(  # no tag: not a key holder's
                header=Header(stamp=sim_stamp(t + 0.01), frame_id="world"), robot_id=2, layer=6)), ns + 1)
            forged += 1
            w.write("/world/ground_truth", serialize_message(SwarmGroundTruth(
                header=Header(stamp=sim_stamp(t), frame_id="world"), robot_ids=list(range(N)),
                x=[p[0] for p in pos], y=[p[1] for p in pos], yaw=[p[2] for p in pos], vx=[0.0] * N,
                vy=[0.0] * N)), ns + 2)
    keyed = read_run(str(bag), swarm_key=key)
    assert keyed.unverified == forged and all(f.layers.get(2) == RobotState.LAYER_PERIMETER for f in keyed.frames)
    plain = read_run(str(bag))
    assert plain.unverified == 0 and any(f.layers.get(2) == 6 for f in plain.frames)
