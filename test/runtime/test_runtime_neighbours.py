"""World + 6 robot processes over Fast DDS: who hears whom, rogue input, a robot killed mid-run.

One world and six robots are started once for the module (the heavy part); each test reads what it
needs from them. Robot 0 filters in DDS (content_filter:=true), the others read the sender position from
each sample (the default). Robots 2, 3 and 4 share one process (--ids 2,3,4, one DDS participant), so their
counts also show that delivery does not depend on how many robot nodes a process holds.
"""
import math
import sys
from pathlib import Path

import pytest

from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus, SwarmGroundTruth, WorldStatus
from ros_probe import probe_node

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "neighbours.yaml"
COMM_RANGE = 1.0
N = 6
SHARED = (2, 3, 4)  # robot nodes of one process


def _swarm6(tmp_path_factory):
    """The run the module's tests watch (a generator: the fixtures below share it or start their own)."""
    from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        group = ProcessGroup(log_dir=tmp_path_factory.mktemp("neighbours"))
        try:
            group.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args",
                                  "-p", f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0",
                                  "-p", "wait_for_robots:=60.0", "-p", "lockstep:=false"], env=env)
            robots = {}
            # free-running: robots are killed and restarted by hand, and some use DDS content filters
            slow = ["-p", "lockstep:=false", "-p", f"comm_range:={COMM_RANGE}", "-p", "filter_margin:=0.3", "-p", "max_speed:=0.005",
                    "-p", "wander_speed:=0.005", "-p", "congregate_speed:=0.005", "-p", "pso_v_max:=0.005"]
            for i in range(N):
                if i in SHARED[1:]:
                    robots[i] = robots[SHARED[0]]
                    continue
                if i in SHARED:
                    cmd = ["--ids", ",".join(map(str, SHARED)), "--ros-args", *slow]
                else:
                    cmd = ["--ros-args", "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}", *slow]
                if i == 0:
                    cmd += ["-p", "content_filter:=true"]
                robots[i] = group.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot", *cmd],
                                        env=env)
            yield env, group, robots
        finally:
            group.stop_all()
            left = group.alive()
            assert not left, [c.name for c in left]


@pytest.fixture(scope="module")
def swarm6(tmp_path_factory):
    """One run for the tests that only watch it."""
    yield from _swarm6(tmp_path_factory)


@pytest.fixture
def own_swarm6(tmp_path_factory):
    """A run of its own for a test that kills robots of it: the watching tests' run stays whole, whatever
    order the workers take the tests in."""
    yield from _swarm6(tmp_path_factory)


def expected_pairs(truth: list[SwarmGroundTruth]) -> dict[int, set[int]]:
    heard = {i: set() for i in range(N)}
    for m in truth:
        pos = dict(zip(m.robot_ids, zip(m.x, m.y)))
        for a in pos:
            for b in pos:
                if a != b and math.dist(pos[a], pos[b]) <= COMM_RANGE:
                    heard[a].add(b)
    return heard


def test_heard_sets_match_ground_truth_and_filter_works(swarm6):
    env, group, robots = swarm6
    status: dict[int, RobotStatus] = {}
    truth: list[SwarmGroundTruth] = []
    with probe_node(env) as node:
        for i in range(N):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", lambda m: status.__setitem__(m.robot_id, m), 10)
        node.create_subscription(SwarmGroundTruth, "/world/ground_truth", truth.append, 10)
        clock = []
        node.create_subscription(WorldStatus, "/world/status", clock.append, 10)
        assert node.spin_until(lambda: clock and clock[-1].sim_time >= 12.0, 90), "world clock did not reach 12 s"
        status.clear()
        assert node.spin_until(lambda: len(status) == N, 20), sorted(status)
    expected = expected_pairs(truth)
    assert expected == {0: {1}, 1: {0}, 2: {3}, 3: {2, 4}, 4: {3}, 5: set()}, "scenario geometry changed"
    for i in range(N):
        assert set(status[i].heard) == expected[i], (i, status[i].heard)
        assert status[i].delivered > 0 or i == 5
    # robot 0 filters in DDS: none of 2..5's hundreds of messages reached it
    assert status[0].out_of_range == 0, status[0]
    # robot 1 (same place, no content filter) received them all and dropped them itself
    assert status[1].out_of_range > 100, status[1]
    # one neighbour in another process (0 hears 1) or in its own (2 hears 3): the same count, and twice that
    # for two neighbours (3 hears 2 and 4, both in its process)
    d = {i: status[i].delivered for i in range(N)}
    assert 0.75 < d[2] / d[0] < 1.33 and 0.75 < d[4] / d[1] < 1.33, d
    assert 1.5 < d[3] / d[2] < 2.5, d
    # robot 2 has robot 4 inside its filter box but beyond comm_range: the distance check drops it
    assert status[2].out_of_range > 0 and 4 not in status[2].heard
    assert status[0].filter_updates >= 1


def _rogue_state(**kw) -> RobotState:
    m = RobotState(robot_id=kw.pop("robot_id", 40), x=1.2, y=1.0)
    for k, v in kw.items():
        setattr(m, k, v)
    return m


def test_rogue_messages_are_rejected_and_robot_keeps_running(swarm6):
    env, group, robots = swarm6
    from collabots_ros.nodes.robot_swarm import EVENT_QOS, POSE_QOS
    status: dict[int, RobotStatus] = {}
    with probe_node(env, "rogue") as node:
        node.create_subscription(RobotStatus, "/robot_0/status", lambda m: status.__setitem__(0, m), 10)
        assert node.spin_until(lambda: 0 in status, 90)  # the module's run may be just starting
        before = status[0].rejected
        pose = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
        chirp = node.create_publisher(Chirp, "/swarm/chirp", EVENT_QOS)
        dep = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
        node.spin_until(lambda: False, 2.0)  # discovery
        nan = float("nan")
        bad_states = [_rogue_state(fitness=nan), _rogue_state(robot_id=99999),
                      _rogue_state(velocity=_twist(1e6)), _rogue_state(best_x=float("inf"), best_y=0.0)]
        bad_chirps = [Chirp(sender_id=41, origin_id=41, x=1.2, y=1.0, strength=nan),
                      Chirp(sender_id=41, origin_id=41, x=1.2, y=1.0, strength=7.0),
                      Chirp(sender_id=41, origin_id=41, x=1.2, y=1.0, target_radius=-1.0)]
        bad_deps = [PheromoneDeposit(sender_id=42, x=1.2, y=1.0, edge_from=[0], edge_to=[1], amounts=[-5.0]),
                    PheromoneDeposit(sender_id=42, x=1.2, y=1.0, edge_from=[0], edge_to=[1], amounts=[nan])]
        for _ in range(5):
            for m in bad_states:
                pose.publish(m)
            for m in bad_chirps:
                chirp.publish(m)
            for m in bad_deps:
                dep.publish(m)
            node.spin_until(lambda: False, 0.2)
        ok = node.spin_until(lambda: status[0].rejected >= before + 5 * (len(bad_chirps) + len(bad_deps)), 15)
        assert ok, (before, status[0].rejected)
        t0 = status[0].header.stamp.sec
        assert node.spin_until(lambda: status[0].header.stamp.sec > t0 + 1, 15), "robot 0 stopped reporting"
    assert robots[0].alive()
    assert 41 not in status[0].heard and 42 not in status[0].heard


def _twist(v):
    from geometry_msgs.msg import Twist
    t = Twist()
    t.linear.x = v
    return t


def test_killed_robot_leaves_world_and_others_running(own_swarm6):
    env, group, robots = own_swarm6
    group.stop(robots[5], sigint_wait=0.0, sigterm_wait=0.0)  # SIGKILL: no goodbye
    world_status: list[WorldStatus] = []
    status: dict[int, RobotStatus] = {}
    with probe_node(env, "watch") as node:
        node.create_subscription(WorldStatus, "/world/status", world_status.append, 10)
        for i in (2, 4):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", lambda m: status.__setitem__(m.robot_id, m), 10)
        # 90 s as the module's first test: at the suite's start the machine runs its longest tests beside this one
        ok = node.spin_until(lambda: world_status and world_status[-1].robots_active == N - 1 and len(status) == 2, 90)
        assert ok, ([w.robots_active for w in world_status], sorted(status))
    assert all(robots[i].alive() for i in robots if i != 5)
    assert group.children[0].alive(), "world died"
