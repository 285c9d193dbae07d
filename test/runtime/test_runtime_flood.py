"""A neighbour flooding /swarm/pheromone and /swarm/pose with oversized and malformed samples does not
wedge a robot process: it keeps hearing its legitimate neighbour and publishing its state, and counts every
sample it takes by its reason (oversized, malformed). Its CPU and state rate under the flood are
bench figures (test/timings.py flood).

Before the robot's swarm subscriptions took raw bytes (collabots_ros/nodes/filtered.py), this flood left
robot 0 silent for good in 4 of 5 runs: its executor taking, again and again, a sample that Fast CDR
failed to deserialise (read_encapsulation throwing inside rmw's take).

The attacker is raw CDR: our .msg definitions with every bound removed, serialised by rosbags (an
independent CDR implementation), and published as bytes under our type names, so the samples are what
an unbounded type of the same name puts on the wire (1 MB deposit_id, 100,000-element arrays), plus
garbage: random payloads and length fields that point past the end.
"""
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from collabots_msgs.msg import PheromoneDeposit, RobotState, RobotStatus
from ros_probe import probe_node
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "test" / "data" / "flood.yaml"
FLOOD_S = 8.0


def unbounded_typestore():
    ts = get_typestore(Stores.ROS2_KILTED)
    types = {}
    for name in ("Header", "PheromoneDeposit", "RobotState"):
        text = (ROOT / "msg_defs" / "msg" / f"{name}.msg").read_text()
        text = re.sub(r"\[<=\d+\]", "[]", re.sub(r"string<=\d+", "string", text))
        types.update(get_types_from_msg(text, f"collabots_msgs/msg/{name}"))
    ts.register(types)
    return ts


def attack_payloads() -> dict[str, list[bytes]]:
    ts = unbounded_typestore()
    T = ts.types
    header = T["collabots_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                            frame_id="w" * 100_000)
    big = np.arange(100_000, dtype=np.uint32)
    dep = T["collabots_msgs/msg/PheromoneDeposit"](
        header=header, sender_id=7, x=1.2, y=1.0, deposit_id="A" * 1_000_000, seq=1, path=big,
        edge_from=big, edge_to=big + 1, amounts=np.full(big.size, 0.5), hops=1, relay_hops=0,
        mac=np.zeros(100_000, dtype=np.uint8))
    vec = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=1.2, y=1.0, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    state = T["collabots_msgs/msg/RobotState"](
        header=header, robot_id=8, x=1.2, y=1.0, pose=pose, velocity=T["geometry_msgs/msg/Twist"](linear=vec, angular=vec),
        layer=1, fitness=0.0, best_x=1.2, best_y=1.0, best_fitness=0.0, on_target=False, target_known=False,
        target_x=0.0, target_y=0.0, target_radius=0.0, perimeter_angle=0.0, links=big, heading_vote=0.0,
        mac=np.zeros(100_000, dtype=np.uint8))
    raw_dep = bytes(ts.serialize_cdr(dep, "collabots_msgs/msg/PheromoneDeposit"))
    raw_state = bytes(ts.serialize_cdr(state, "collabots_msgs/msg/RobotState"))
    rng = np.random.default_rng(13)
    garbage = [b"\x00\x01\x00\x00" + rng.bytes(n) for n in (3, 64, 1000, 70_000)]
    # a well-formed prefix whose next length field claims 4 GB
    garbage.append(raw_dep[:24] + b"\xff\xff\xff\xff" + b"\x00" * 64)
    return {"pheromone": [raw_dep, *garbage], "pose": [raw_state, *garbage]}


def expected_rejection(data: bytes, here: tuple[float, float], comm_range: float, own_id: int = 0) -> str | None:
    """The reason a robot node at `here` must count this raw sample with (the screen of nodes/filtered.py:
    oversized; else unread when its readable sender is the node itself or out of range; else malformed when it
    does not deserialise), None when it is not rejected there or only its checks can tell."""
    import math

    from rclpy.serialization import deserialize_message

    from collabots_ros.nodes.screen import MAX_SAMPLE_BYTES
    from collabots_ros.wire import sender
    if len(data) > MAX_SAMPLE_BYTES:
        return "oversized sample"
    who = sender(data)
    if who is not None and (who[0] == own_id or math.hypot(who[1] - here[0], who[2] - here[1]) > comm_range):
        return None
    try:
        deserialize_message(data, PheromoneDeposit)
    except Exception:  # noqa: BLE001 - what rmw raises for bytes that are not one
        return "malformed sample"
    return None


def cpu_seconds(pgid: int) -> float:
    """user + system CPU of every process in the group (the venv's python re-executes itself once)."""
    total = 0
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            st = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(st[2]) == pgid:
            total += int(st[11]) + int(st[12])
    return total / os.sysconf("SC_CLK_TCK")


@pytest.mark.timeout(180)
def test_oversized_flood_does_not_wedge_a_robot(ros_env, procs):
    from rclpy.duration import Duration
    from summary import rejections

    from collabots_ros.nodes.robot_swarm import EVENT_QOS, POSE_QOS
    payloads = attack_payloads()
    assert len(payloads["pheromone"][0]) > 3_000_000 and len(payloads["pose"][0]) > 400_000
    procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p", f"scenario:={SCENARIO}",
                          "-p", "real_time_factor:=1.0", "-p", "wait_for_robots:=60.0", "-p", "lockstep:=false"],
                env=ros_env)
    robots = [procs.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args",
                                         "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}", "-p", "comm_range:=1.0",
                                         "-p", "lockstep:=false",
                                         "-p", "max_speed:=0.005", "-p", "wander_speed:=0.005",
                                         "-p", "congregate_speed:=0.005", "-p", "pso_v_max:=0.005"], env=ros_env)
              for i in range(2)]
    status: list[RobotStatus] = []
    states: list[float] = []  # wall times of robot 0's own RobotState
    with probe_node(ros_env, "attacker") as node:
        node.create_subscription(RobotStatus, "/robot_0/status", status.append, 10)
        node.create_subscription(RobotState, "/swarm/pose",
                                 lambda m: states.append(time.monotonic()) if m.robot_id == 0 else None, POSE_QOS)
        dep_pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
        # a second writer for the samples that are counted one by one: its acknowledgements are its own,
        # not held up by the megabyte deposits the first keeps sending
        counted_pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
        pose_pub = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
        assert node.spin_until(lambda: status and 1 in status[-1].heard, 90), "robot 0 never heard robot 1"
        node.spin_until(lambda: False, 1.0)  # the attacker's writers match the robots' readers
        before = status[-1]
        t0 = time.monotonic()
        k, expected, unacked = 0, {}, 0
        big, rest = payloads["pheromone"][0], payloads["pheromone"][1:]

        def credit(data: bytes) -> None:  # reliable and acknowledged by both robots: robot 0 must count it
            if reason := expected_rejection(data, (1.0, 1.0), 1.0):
                expected[reason] = expected.get(reason, 0) + 1

        pending, j = None, 0
        while time.monotonic() - t0 < FLOOD_S:
            dep_pub.publish(big)  # 3 MB, 20 a second: DDS may drop some of these from its history, uncounted
            pose_pub.publish(payloads["pose"][k % len(payloads["pose"])])  # best-effort: may be lost, uncounted
            # garbage and a 70 kB sample, one at a time, the next once the last is acknowledged
            if pending is None or counted_pub.wait_for_all_acked(Duration(seconds=0)):
                if pending is not None:
                    credit(pending)
                pending, j = rest[j % len(rest)], j + 1
                counted_pub.publish(pending)
            k += 1
            node.spin_until(lambda: False, 0.05)
        if counted_pub.wait_for_all_acked(Duration(seconds=10)):
            credit(pending)
        else:
            unacked += 1
        flood_wall = time.monotonic() - t0
        # afterwards robot 0 still reports, hears robot 1 and publishes its own state
        n_status, n_states = len(status), len(states)
        t1 = time.monotonic()
        ok = node.spin_until(lambda: len(status) >= n_status + 3 and len(states) >= n_states + 10, 60)
        node.spin_until(lambda: False, 2.0)
        # a wedged robot takes the same sample forever (Executor._take_subscription): silent, not dead
        assert ok, f"robot 0 silent after the flood: {len(status) - n_status} status, {len(states) - n_states} states"
        after = status[-1]
    assert all(r.alive() for r in robots), [r.log_tail() for r in robots]
    assert after.delivered > before.delivered and after.neighbours >= 1 and 1 in after.heard, after
    # robot 0's state kept flowing during the flood too: some in its second half (at whatever rate the load allows)
    assert [t for t in states if t0 + flood_wall / 2 <= t <= t0 + flood_wall], "robot 0 silent during the flood"
    assert sum(expected.values()) >= 1, (expected, k, unacked)  # under load a 70 kB sample may go unacknowledged
    procs.stop(robots[0])
    counted = rejections(robots[0].log_path.read_text(), 0)
    # robot 0 counts what it takes, under its reason. Not every acknowledged sample: the 3 MB flood on the same
    # topic can push one out of the reader's history before the robot's tick takes it (a CI run: 96 oversized
    # acknowledged, 0 taken); the exact count of every fake is the hijack tests' (no flood beside them)
    assert counted.get("oversized sample", 0) + counted.get("malformed sample", 0) >= 1, (expected, counted)
    assert set(counted) <= {"oversized sample", "malformed sample", "stamped outside the lockstep periods"}, counted
    print(f"flood: {k} rounds in {flood_wall:.1f} s ({unacked} counted samples not acknowledged); robot 0 "
          f"counted {counted}, expected at least {expected}; recovery {time.monotonic() - t1:.1f} s, "
          f"load {os.getloadavg()[0]:.1f}")
