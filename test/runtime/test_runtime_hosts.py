"""The swarm across hosts: four network namespaces on a bridge (collabots_ros/netns.py) stand for four machines.

The world host runs `swarm --world-only` with a discovery server it starts; robots 0-3 and 4-7 run on two
other hosts (`swarm --robots-only --ids ...`, one process of four robot nodes each); a recorder on a fourth host records the run. All over UDP
between the namespaces, one ROS_DOMAIN_ID, in lockstep at 1.5x, for 32 sim s of perimeter8's seed 1: past the
first robot on the target area (27.8 s) and its call. Every robot's heard set agrees with the ground-truth
neighbours, the robot hosts stop cleanly when the world does, and the bag opens in `collabots bag info` and
in rosbags. Then the same seed on one host in one robot process, as fast as the machine allows: the same run (result.json field by
field, the bag's ground truth and poses message for message). That seed's run goes on to a perimeter at
56.4 s (test_runtime_perimeter.py, the same seed on one host; lockstep makes host and packing no part of a
run). Skipped where namespaces cannot be made.
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from runs import COMPARED_TOPICS, bag_content, comparable, differences

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "data" / "perimeter8.yaml"
BOUND = 32.0  # sim s: seed 1 has its first robot on the target area at 27.8 s (test_runtime_perimeter.py)
COMM_RANGE = 1.5  # config/robot.yaml
SLACK = 0.15  # m: poses are up to one state period old when the distance check runs
pytestmark = pytest.mark.timeout(600)


@pytest.fixture
def net():
    from collabots_ros.netns import NetnsUnavailable, TestNet, leftovers
    try:
        n = TestNet(["world", "robots_a", "robots_b", "recorder"])
    except NetnsUnavailable as e:
        pytest.skip(f"no test hosts: {e}")
    try:
        yield n
    finally:
        left = n.close()
        assert not left and not leftovers(n.prefix), f"namespaces left behind: {left}"


def swarm_cmd(out: Path, domain: str, *part: str, rtf: str = "1.5", duration: float = BOUND) -> list[str]:
    return [sys.executable, "-m", "collabots_ros.swarm", "--scenario", str(SCENARIO), "--seed", "1",
            "--duration", str(duration), "--real-time-factor", rtf, "--out", str(out), "--domain-id", domain,
            "--progress", "10", "--no-plots", *part]


def test_world_robots_and_recorder_on_four_hosts(net, procs, ros_env, tmp_path):
    from collabots_ros.processes import isolated_env
    domain = ros_env["ROS_DOMAIN_ID"]
    server = f"{net.addr['world']}:11811"
    bag = tmp_path / "hosts.mcap"
    rec_env = isolated_env(int(domain), ros_env, network=True, discovery_server=server, sees_all=True)
    recorder = procs.start("recorder", net.cmd("recorder", [
        sys.executable, "-m", "collabots_ros.nodes.recorder", "-o", str(bag),
        "--exclude", "/robot_*/proximity", "/robot_*/light", "/robot_*/ground", "/robot_*/odom"]), env=rec_env)
    world = procs.start("world_host", net.cmd("world", swarm_cmd(
        tmp_path / "world", domain, "--network", "--world-only", "--discovery-server", f"start={server}")),
        env=ros_env)
    hosts = [procs.start(f"{h}_host", net.cmd(h, swarm_cmd(
        tmp_path / h, domain, "--network", "--robots-only", "--ids", ids, "--discovery-server", server,
        "--world-timeout", "6", "--nodes-per-process", "4", duration=2 * BOUND)),  # longer than the world's run: they stop as its clock does
        env=ros_env) for h, ids in (("robots_a", "0-3"), ("robots_b", "4-7"))]
    assert world.proc.wait(timeout=480) == 0, world.log_tail(30)
    for h in hosts:  # they notice the world's clock has stopped and stop their robots
        assert h.proc.wait(timeout=60) == 0, h.log_tail(30)
        assert "the world's clock stopped" in h.log_tail(40), h.log_tail(30)
    procs.stop(recorder, sigint_wait=10.0)

    res = json.loads((tmp_path / "world" / "result.json").read_text())
    assert res["sim_time"] >= BOUND - 0.3 and not res["died"], world.log_tail(30)
    assert res["first_on_target"] is not None and abs(res["first_on_target"] - 27.8) <= 0.5, res["first_on_target"]
    assert sorted(res["final_positions"]) == [str(i) for i in range(8)]
    for h in ("robots_a", "robots_b"):  # the robot hosts measured the same run from where they were
        theirs = json.loads((tmp_path / h / "result.json").read_text())
        assert (tmp_path / h / "logs").is_dir() and BOUND - 1.0 <= theirs["sim_time"] <= BOUND + 1.0, theirs["sim_time"]

    info = subprocess.run([sys.executable, "-m", "collabots_ros.cli", "bag", "info", str(bag)],
                          check=False, capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert "/world/ground_truth" in info.stdout and "/robot_7/status" in info.stdout, info.stdout
    heard, truth = read_with_rosbags(bag)
    assert len(truth) > 50 and sorted(heard) == list(range(8)), (len(truth), sorted(heard))
    check_heard_sets(heard, truth)

    # the same seed on one host, unpaced: the same run
    one = tmp_path / "one_host"
    r = subprocess.run(swarm_cmd(one, domain, "--no-markers", "--record", str(one / "run.mcap"),
                                 "--record-exclude", "/robot_*/sensors", "--nodes-per-process", "8", rtf="0"),
                       env=ros_env, capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    diff = differences(comparable(tmp_path / "world" / "result.json"), comparable(one / "result.json"))
    assert not diff, f"four hosts against one: result.json differs: {str(diff)[:2000]}"
    hosts_bag, one_bag = bag_content(bag), bag_content(one / "run.mcap")
    for topic in COMPARED_TOPICS:
        assert hosts_bag[topic] == one_bag[topic], (topic, len(hosts_bag[topic]), len(one_bag[topic]))


def read_with_rosbags(bag: Path) -> tuple[dict[int, set[int]], list[tuple[int, dict[int, tuple[float, float]]]]]:
    """Each robot's last heard set and every ground-truth frame (log time, positions), by rosbags."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    heard: dict[int, set[int]] = {}
    truth = []
    with Reader(bag) as r:
        for c in r.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        wanted = [c for c in r.connections if c.topic == "/world/ground_truth" or c.topic.endswith("/status")
                  and c.topic.startswith("/robot_")]
        for c, t, raw in r.messages(connections=wanted):
            m = store.deserialize_cdr(raw, c.msgtype)
            if c.topic == "/world/ground_truth":
                truth.append((t, dict(zip(m.robot_ids.tolist(), zip(m.x.tolist(), m.y.tolist())))))
            else:
                heard[int(m.robot_id)] = set(m.heard.tolist())
    return heard, truth


def check_heard_sets(heard: dict[int, set[int]], truth: list) -> None:
    """Who heard whom, against the ground truth of the whole run: a pair within range (by SLACK) for
    1 s of recorded frames must have been heard; a pair never within range (by SLACK) must not."""
    must, may = set(), set()
    run: dict[tuple[int, int], int] = {}
    frames_per_s = max(1, round(len(truth) / max(1e-9, (truth[-1][0] - truth[0][0]) * 1e-9)))
    for _t, pos in truth:
        for a in pos:
            for b in pos:
                if a == b:
                    continue
                d = math.dist(pos[a], pos[b])
                if d <= COMM_RANGE + SLACK:
                    may.add((a, b))
                run[(a, b)] = run.get((a, b), 0) + 1 if d <= COMM_RANGE - SLACK else 0
                if run[(a, b)] >= frames_per_s:
                    must.add((a, b))
    for i, h in heard.items():
        got = {(i, j) for j in h}
        assert {p for p in must if p[0] == i} <= got, (i, sorted(h), sorted(p[1] for p in must if p[0] == i))
        assert got <= may, (i, sorted(h), sorted(p[1] for p in may if p[0] == i))
    assert len(must) >= 8, "too few pairs in range to tell"
