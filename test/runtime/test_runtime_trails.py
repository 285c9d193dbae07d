"""World + one robot process over Fast DDS: a trail heard from a neighbour leads it through the opening.

The robot starts at (1.4, 1.5) beside the wall of test/data/trail_wall.yaml; the light and the straight line
to the target lie through the wall. The test sends it one PheromoneDeposit (as a robot that reached the target
would) on the loop-erased path through the opening at y 2.1-3.0, and follows the body on ground truth.
"""
import itertools
import math
import sys
import time
from pathlib import Path

import pytest
from collabots_msgs.msg import PheromoneDeposit, SwarmGroundTruth
from ros_probe import probe_node

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "trail_wall.yaml"
TARGET, REACH = (3.3, 0.8), 0.88  # the ring radius 0.78 plus its tolerance, as the trails experiment counts
INJECT_AT = 4.0  # sim s: the trail is handed to the robot with this period (lockstep), whenever it was sent
TRAIL_XY = [(1.5, 1.5), (1.5, 2.0), (1.5, 2.5), (2.0, 2.5), (2.5, 2.5), (3.0, 2.0), (3.0, 1.5), (3.5, 1.0)]


def off_trail(x: float, y: float) -> float:
    """Distance from (x, y) to the trail's polyline."""
    best = math.inf
    for (ax, ay), (bx, by) in itertools.pairwise(TRAIL_XY):
        dx, dy = bx - ax, by - ay
        u = max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.dist((x, y), (ax + u * dx, ay + u * dy)))
    return best


@pytest.mark.timeout(280)  # about 30 wall s with nothing else running; sim time bounds the assertion
def test_a_robot_given_a_trail_follows_it_through_the_opening(tmp_path):
    from collabots_ros.core.topomap import TopologicalMap
    from collabots_ros.nodes.convert import to_time
    from collabots_ros.nodes.robot_swarm import EVENT_QOS
    from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env
    topomap = TopologicalMap.grid(0.0, 0.0, 4.0, 3.0, 0.5)  # the robot's own map (arena 4 x 3, spacing 0.5)
    path = [topomap.nearest_place(x, y) for x, y in TRAIL_XY]
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        group = ProcessGroup(log_dir=tmp_path)
        try:
            group.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args",
                                  "-p", f"scenario:={SCENARIO}",
                                  "-p", "wait_for_robots:=60.0", "-p", "duration:=80.0",
                                  "-p", "real_time_factor:=2.0"], env=env)
            robot = group.start("robot_0", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args",
                                            "-p", "robot_id:=0", "-r", "__ns:=/robot_0", "-p", "arena_width:=4.0",
                                            "-p", "arena_height:=3.0", "-p", "assembly:=false"], env=env)
            track: list[tuple[float, float, float]] = []
            with probe_node(env) as node:
                def on_truth(m: SwarmGroundTruth) -> None:
                    if m.robot_ids:
                        track.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.x[0], m.y[0]))
                node.create_subscription(SwarmGroundTruth, "/world/ground_truth", on_truth, 10)
                pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
                assert node.spin_until(lambda: bool(track), 60), "no ground truth from the world"
                dep = PheromoneDeposit(sender_id=42, x=1.4, y=1.5, deposit_id="42:1", seq=1, path=path,
                                       edge_from=path[:-1], edge_to=path[1:], amounts=[0.9] * (len(path) - 1),
                                       hops=len(path) - 1)
                # the robot subscribes once it has odometry; under load discovery takes seconds (a CI run sent
                # 10 samples over 3 s before the match and the robot heard none)
                assert node.spin_until(lambda: pub.get_subscription_count() > 0, 60), "robot never subscribed"
                sent = [-math.inf]

                def resend_until_there() -> bool:
                    # re-sent every second until the end: the robot merges deposit 42:1 once and counts the
                    # rest as duplicates
                    if time.monotonic() - sent[0] >= 1.0:
                        # stamped for sim 4 s, which the world (paced to 2x) reaches a few wall s after its start:
                        # lockstep holds the deposit until that period, so the run is the same whenever it was sent
                        # (a later first send, on a slow machine: 1 sim s ahead of the world's last ground truth)
                        dep.header.stamp = to_time(max(INJECT_AT, track[-1][0] + 1.0))
                        pub.publish(dep)
                        sent[0] = time.monotonic()
                    return bool(track) and (math.dist(track[-1][1:], TARGET) <= REACH or track[-1][0] >= 75.0)
                node.spin_until(resend_until_there, 240)
                arrived = math.dist(track[-1][1:], TARGET) <= REACH
            assert robot.alive()
        finally:
            group.stop_all()
            left = group.alive()
            assert not left, [c.name for c in left]
    t, x, y = track[-1]
    summary = [ln for ln in (tmp_path / "robot_0.log").read_text().splitlines() if "pheromone:" in ln]
    assert arrived, f"not at the target by sim {t:.1f} s: at ({x:.2f}, {y:.2f}); {summary}"
    assert summary and "merged 1," in summary[-1], summary
    crossing = [(px, py) for _, px, py in track if 1.9 < px < 2.1]
    assert crossing and min(py for _, py in crossing) > 2.1, "crossed x = 2 elsewhere than the opening"
    # it walked the trail: the light alone would have pressed it into the wall at y ~ 1
    near = sum(off_trail(px, py) < 0.45 for _, px, py in track) / len(track)
    assert near > 0.8, f"only {near:.0%} of its positions within 0.45 m of the trail"
    print(f"trail walked: at the target at sim {t:.1f} s, {near:.0%} of positions near the trail")
    assert t < 70.0, f"took until sim {t:.1f} s"
