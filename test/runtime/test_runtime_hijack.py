"""An attacker on the swarm's domain chirps a fake target and an absurd meeting point over real DDS: from
an id no robot hears (900, the hijack of issue 13) and under a real robot's id. Neither robot adopts the
fake target (their own RobotStates say so) and every fake chirp is counted in RobotStatus.rejected."""
import math
import sys
import time
from pathlib import Path

import pytest
from collabots_msgs.msg import Chirp, RobotState, RobotStatus
from ros_probe import probe_node

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "test" / "data" / "flood.yaml"  # robots at (1, 1) and (1.6, 1), the target far away
FAKE = (0.8, 0.8)
ATTACK_S = 6.0


def fake(sender, kind, x, y, tx, ty, seq, r=0.3):
    m = Chirp(sender_id=sender, x=x, y=y, origin_id=sender, seq=seq, kind=kind, target_radius=r, strength=1.0, hops=0)
    m.header.frame_id = "world"
    m.target.x, m.target.y = tx, ty
    return m


@pytest.mark.timeout(120)
def test_fake_chirps_over_dds_are_rejected_and_counted(ros_env, procs):
    from collabots_ros.nodes.robot import EVENT_QOS, POSE_QOS
    procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p",
                          f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0", "-p", "wait_for_robots:=60.0"],
                env=ros_env)
    robots = [procs.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args",
                                         "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}", "-p", "comm_range:=1.0",
                                         "-p", "arena_width:=10.0", "-p", "arena_height:=10.0",
                                         "-p", "max_speed:=0.005", "-p", "wander_speed:=0.005",
                                         "-p", "congregate_speed:=0.005", "-p", "pso_v_max:=0.005"], env=ros_env)
              for i in range(2)]
    status: dict[int, list[RobotStatus]] = {0: [], 1: []}
    targets: list[tuple[int, float, float]] = []  # (robot, target_x, target_y) of every target_known state
    pos: dict[int, tuple[float, float]] = {}

    def on_state(m: RobotState) -> None:
        pos[m.robot_id] = (m.x, m.y)
        if m.target_known:
            targets.append((m.robot_id, m.target_x, m.target_y))

    with probe_node(ros_env, "attacker") as node:
        for i in (0, 1):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", status[i].append, 10)
        node.create_subscription(RobotState, "/swarm/pose", on_state, POSE_QOS)
        pub = node.create_publisher(Chirp, "/swarm/chirp", EVENT_QOS)
        assert node.spin_until(lambda: all(s and (1 - i) in s[-1].heard for i, s in status.items()), 90), \
            "the robots never heard each other"
        before = {i: s[-1].rejected for i, s in status.items()}
        t0, seq = time.monotonic(), 0
        while time.monotonic() - t0 < ATTACK_S:
            seq += 1
            x1, y1 = pos[1]
            for m in (fake(900, Chirp.TARGET_FOUND, 1.2, 1.0, *FAKE, seq),  # nobody hears 900
                      fake(900, Chirp.ASSEMBLE, 1.2, 1.0, -406.0, 1.0, seq, r=0.0),
                      fake(1, Chirp.TARGET_FOUND, x1 - 0.5, y1 - 0.3, *FAKE, seq),  # robot 1's id, elsewhere
                      fake(1, Chirp.ASSEMBLE, x1, y1, -406.0, 1.0, seq, r=0.0)):  # robot 1's id and place
                m.header.stamp = node.get_clock().now().to_msg()
                pub.publish(m)
            node.spin_until(lambda: False, 0.1)
        n0 = len(status[0])
        node.spin_until(lambda: len(status[0]) >= n0 + 2, 10)
        after = {i: s[-1].rejected for i, s in status.items()}
    assert all(r.alive() for r in robots), [r.log_tail() for r in robots]
    fakes = [t for t in targets if math.hypot(t[1] - FAKE[0], t[2] - FAKE[1]) < 1.0]
    assert not fakes, f"adopted the fake target: {fakes[:5]}"
    # robot 0: 900's two kinds and robot 1's two forgeries; robot 1 drops its own id's (an echo) and hears 900
    assert after[0] - before[0] >= 4 * seq * 0.5, (before, after, seq)
    assert after[1] - before[1] >= 2 * seq * 0.5, (before, after, seq)
    procs.stop(robots[0])  # its summary names the reasons
    summary = robots[0].log_tail(5)
    for reason in ("chirp sender not heard on /swarm/pose", "chirp sender not where its RobotState says",
                   "meeting point outside the arena"):
        assert reason in summary, summary
