"""UDP only, no shared memory: the cause of the one known freeze (a robot SIGKILLed while it held a Fast DDS
shared-memory port mutex blocked the world for good) cannot occur.

One world and six robots run for the module. No process of the run maps a Fast DDS shared-memory segment
(a LOCALHOST-range control does, so the check can fail); another domain hears nothing of the run; and
10 SIGKILLs of robot processes while they publish, 8 of them restarted, leave the world and the other robots
running.
"""
import os
import signal
import sys
import time
from pathlib import Path

import pytest
from collabots_msgs.msg import RobotState, RobotStatus, WorldStatus
from ros_probe import probe_node

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "neighbours.yaml"
N = 6
VICTIMS = (0, 1, 2, 3)  # killed and restarted; 4 and 5 run throughout
KILLS = 10  # each victim killed two or three times; the last two stay dead
pytestmark = pytest.mark.timeout(300)


def robot_cmd(i: int) -> list[str]:
    return [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args", "-p", f"robot_id:={i}",
            "-r", f"__ns:=/robot_{i}", "-p", "comm_range:=1.0", "-p", "lockstep:=false"]


def _swarm6(tmp_path_factory):
    """The run the module's tests watch (a generator: the fixtures below share it or start their own)."""
    from collabots_ros.processes import DomainLease, ProcessGroup, isolated_env
    with DomainLease() as lease:
        env = isolated_env(lease.domain_id)
        group = ProcessGroup(log_dir=tmp_path_factory.mktemp("transports"))
        try:
            world = group.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args",
                                          "-p", f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0",
                                          "-p", "wait_for_robots:=60.0", "-p", "lockstep:=false"], env=env)
            robots = {i: group.start(f"robot_{i}", robot_cmd(i), env=env) for i in range(N)}
            yield env, group, world, robots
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


def group_pids(pgid: int) -> list[int]:
    """Every process of a child's process group (the wheels' bootstrapper may re-exec in a child)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[2]) == pgid:
                pids.append(int(d.name))
    return pids


def is_fastdds_shm(path: str) -> bool:
    """Fast DDS's segments, port files and their semaphores (other users of /dev/shm, e.g. lttng, are not)."""
    name = path.rsplit("/", 1)[-1]
    return path.startswith("/dev/shm/") and name.removeprefix("sem.").startswith(("fastdds", "fastrtps"))


def shm_mappings(pgid: int) -> list[str]:
    """Fast DDS shared-memory files a process group maps or holds open."""
    found = []
    for pid in group_pids(pgid):
        try:
            maps = Path(f"/proc/{pid}/maps").read_text()
            fds = [os.readlink(f) for f in Path(f"/proc/{pid}/fd").iterdir()]
        except OSError:
            continue
        found += [p for p in [line.split()[-1] for line in maps.splitlines()] + fds if is_fastdds_shm(p)]
    return found


def wait_running(env, n_status: int, timeout: float) -> dict[int, RobotStatus]:
    """Until n_status robots have reported. Half way, a probe still missing some starts again as a new
    participant: once in a clean-clone suite one robot's status never reached a probe in 120 s while the
    other five did (a DDS match that never came, as the lockstep start-up's docs/lockstep.md describes)."""
    status: dict[int, RobotStatus] = {}
    for attempt in (1, 2):
        with probe_node(env, f"up{attempt}") as node:
            for i in range(N):
                node.create_subscription(RobotStatus, f"/robot_{i}/status",
                                         lambda m: status.__setitem__(m.robot_id, m), 10)
            if node.spin_until(lambda: len(status) >= n_status, timeout / 2):
                return status
    raise AssertionError(f"robots reporting: {sorted(status)}")


def test_no_process_of_a_run_maps_fastdds_shared_memory(swarm6, procs, ros_env):
    env, _group, world, robots = swarm6
    wait_running(env, N, 120)
    for c in [world, *robots.values()]:
        assert group_pids(c.pid), f"{c.name} is gone"
        assert shm_mappings(c.pid) == [], (c.name, shm_mappings(c.pid))
    # control: the LOCALHOST range (what the project used before) does map shared memory
    control_env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    control_env.pop("FASTDDS_DEFAULT_PROFILES_FILE")
    ctl = procs.start("control", robot_cmd(0)[:3] + ["--ros-args", "-p", "robot_id:=9", "-r", "__ns:=/robot_9"],
                      env=control_env)
    deadline = time.monotonic() + 60
    while not shm_mappings(ctl.pid) and time.monotonic() < deadline and ctl.alive():
        time.sleep(0.5)
    assert shm_mappings(ctl.pid), "the control mapped no shared memory: the check is blind"


def test_another_domain_hears_nothing_of_the_run(swarm6, ros_env):
    env, _group, _world, _robots = swarm6
    from collabots_ros.nodes.robot_swarm import POSE_QOS
    assert ros_env["ROS_DOMAIN_ID"] != env["ROS_DOMAIN_ID"]
    wait_running(env, N, 120)  # the module's run may be just starting (this test may be its first)
    here, there = [], []
    with probe_node(ros_env, "other_domain") as other:
        other.create_subscription(RobotState, "/swarm/pose", there.append, POSE_QOS)
        other.create_subscription(WorldStatus, "/world/status", there.append, 10)
        with probe_node(env, "same_domain") as same:
            same.create_subscription(RobotState, "/swarm/pose", here.append, POSE_QOS)
            t0 = time.monotonic()  # at least 6 s, and until the run's own domain has heard enough to tell
            while time.monotonic() - t0 < 6.0 or (len(here) <= 20 and time.monotonic() - t0 < 60.0):
                same.spin_until(lambda: False, 0.1)
                other.spin_until(lambda: False, 0.1)
    assert len(here) > 20, "the run's own domain heard too little to tell"
    assert there == []


def test_10_robot_kills_leave_world_and_other_robots_running(own_swarm6):
    env, group, world, robots = own_swarm6
    wait_running(env, N, 120)
    world_status: list[WorldStatus] = []
    status: dict[int, RobotStatus] = {}
    kills, restarts = 0, 0
    with probe_node(env, "fault") as node:
        node.create_subscription(WorldStatus, "/world/status", world_status.append, 10)
        for i in range(N):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", lambda m: status.__setitem__(m.robot_id, m), 10)
        while kills < KILLS:
            node.spin_until(lambda: False, 1.2)
            victim = min((i for i in VICTIMS if robots[i].alive()), key=lambda i: robots[i].started, default=None)
            if victim is None:
                continue
            for pid in group_pids(robots[victim].pid):  # no goodbye, while it publishes
                os.kill(pid, signal.SIGKILL)
            robots[victim].expected_exit = True
            robots[victim].proc.wait(timeout=10)
            kills += 1
            if kills <= KILLS - 2:
                robots[victim] = group.start(f"robot_{victim}_{kills}", robot_cmd(victim), env=env)
                restarts += 1
        t_last_kill = world_status[-1].sim_time if world_status else 0.0
        stamps = {i: status[i].header.stamp.sec for i in (4, 5) if i in status}
        # the world's clock runs on, the untouched robots go on reporting
        assert node.spin_until(lambda: world_status[-1].sim_time > t_last_kill + 5.0, 60), \
            f"world clock stuck at {world_status[-1].sim_time:.1f} s (last kill at {t_last_kill:.1f} s)"
        assert node.spin_until(lambda: all(i in status and status[i].header.stamp.sec > stamps.get(i, -1) + 2
                                           for i in (4, 5)), 30), "robots 4 and 5 stopped reporting"
        # the restarted ones rejoin: 6 robots minus the 2 not restarted
        alive_ids = {i for i in range(N) if robots[i].alive()}
        assert len(alive_ids) == N - 2
        status.clear()
        assert node.spin_until(lambda: alive_ids <= set(status), 60), f"reporting after the kills: {sorted(status)}"
    assert world.alive() and robots[4].alive() and robots[5].alive()
    assert kills == KILLS and restarts == KILLS - 2
