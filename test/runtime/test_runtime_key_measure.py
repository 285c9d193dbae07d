"""The swarm key covers the launcher's measurement too (docs/security.md): with the robots keyed, an attacker
without the key publishes RobotStates under a real robot's id, on the target area, unsigned and with a
wrong tag, all through a lockstep run. The measurement refuses and counts every one it takes under its
reason, so the forged robot is never on the target in result.json (nobody reaches it in this short run);
the markers node, keyed by the launcher too, draws none of them."""
import contextlib
import json
import math
import re
import subprocess
import sys
import threading

import pytest
from builtin_interfaces.msg import Time
from collabots_msgs.msg import RobotState
from ros_probe import probe_node
from rosgraph_msgs.msg import Clock

pytestmark = pytest.mark.timeout(300)
TARGET = (3.2, 3.2)  # the small scenario's target area
FORGE_UNTIL = 9.0  # sim s; the run goes on to 12


@contextlib.contextmanager
def launched(cmd: list[str], env: dict, timeout: float = 240):
    """The launcher, running while the body attacks it; leaving, it must have exited 0 (else its output)."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text: list[str] = []
    reader = threading.Thread(target=lambda: text.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        yield proc
        assert proc.wait(timeout=timeout) == 0, "".join(text)[-3000:]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join(timeout=10)


def forged(rid: int, t: float, mac: bytes) -> RobotState:
    m = RobotState(robot_id=rid, x=TARGET[0], y=TARGET[1], layer=RobotState.LAYER_PERIMETER, fitness=0.9,
                   best_x=TARGET[0], best_y=TARGET[1], best_fitness=0.9, on_target=True, target_known=True,
                   target_x=TARGET[0], target_y=TARGET[1], target_radius=0.4, perimeter_angle=math.nan,
                   heading_vote=math.nan)
    m.header.stamp = Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y, m.pose.orientation.w = TARGET[0], TARGET[1], 1.0
    m.mac = list(mac)
    return m


def test_keyed_measurement_refuses_forged_states_of_a_real_robot(ros_env, tmp_path):
    from rclpy.qos import qos_profile_sensor_data

    from collabots_ros.nodes.robot_swarm import LOCKSTEP_POSE_QOS
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "small", "--robots", "4", "--duration", "12",
           "--seed", "2", "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--quiet", "--no-plots",
           "--robot-param", f"swarm_key_file:={key}", "--nodes-per-process", "2"]
    sent = {"unsigned": 0, "bad": 0}
    with probe_node(ros_env, "forger") as node:
        clock = [None]
        node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9),
                                 qos_profile_sensor_data)
        pub = node.create_publisher(RobotState, "/swarm/pose", LOCKSTEP_POSE_QOS)
        with launched(cmd, ros_env) as run:
            while run.poll() is None:
                node.spin_until(lambda: False, 0.05)
                if clock[0] is None or not 0.5 <= clock[0] <= FORGE_UNTIL:
                    continue  # none after FORGE_UNTIL: every forgery reaches the measurement while it takes them
                t = clock[0] + 0.3  # a little ahead of the world: held by the observer, then checked
                pub.publish(forged(0, t, b""))
                sent["unsigned"] += 1
                pub.publish(forged(0, t, bytes(32)))
                sent["bad"] += 1
    res = json.loads((out / "result.json").read_text())
    rejected = res["measurement_rejected"]
    assert sent["unsigned"] >= 20, sent
    # every forgery was refused and counted, under its reason: a tag missing or wrong, or (the forger's clock
    # lagging the run) stamped in a period already handed out; nothing else was refused
    assert set(rejected) <= {"unsigned message", "bad MAC", "stamped outside the lockstep periods"}, rejected
    assert sum(rejected.values()) == sum(sent.values()), (rejected, sent)
    assert rejected.get("unsigned message", 0) > 0 and rejected.get("bad MAC", 0) > 0, rejected
    assert res["first_on_target"] is None and "0" not in res["reached"], res
    assert not res["died"] and res["sim_time"] >= 11.5, res
    # the markers node, given the key by the launcher, drew none of them (best effort: it counts those it got)
    drawn = re.search(r"(\d+) refused by the swarm key", (out / "logs" / "markers.log").read_text())
    assert drawn and int(drawn.group(1)) > 0, (out / "logs" / "markers.log").read_text()[-500:]


def test_keyed_lockstep_ignores_forged_steps_and_step_commands(ros_env, tmp_path):
    """The lockstep channel under the key: an attacker without it sends the world StepCommands under every
    robot's id and the observer's (full speed ahead, a stop, a LEAVE), a process's StepCommands for all the
    robots, and sends the robots and the observer
    Steps (a stop, a period far ahead), unsigned and mis-tagged, through the whole run. None has any effect:
    the run is the same as without the attacker (result.json field by field, but for what the measurement
    counted as refused), and the world counts the StepCommands it refused."""
    from collabots_msgs.msg import Step, StepCommand, StepCommands
    from runs import comparable, differences

    from collabots_ros.nodes.lockstep import BATCH_TOPIC, COMMAND_QOS, COMMAND_TOPIC, STEP_QOS, STEP_TOPIC
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")

    def run(out, attack: bool):
        cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "small", "--robots", "4", "--duration", "8",
               "--seed", "3", "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--quiet", "--no-markers", "--no-plots",
               "--robot-param", f"swarm_key_file:={key}", "--nodes-per-process", "2"]
        sent = 0
        with probe_node(ros_env, "forger") as node:
            steps = node.create_publisher(Step, STEP_TOPIC, STEP_QOS)
            commands = node.create_publisher(StepCommand, COMMAND_TOPIC, COMMAND_QOS)
            batches = node.create_publisher(StepCommands, BATCH_TOPIC, COMMAND_QOS)
            with launched(cmd, ros_env) as proc:
                k = 0
                while attack and proc.poll() is None:
                    k += 1
                    for mac in (b"", bytes(32)):
                        for rid in range(4):
                            commands.publish(StepCommand(robot_id=rid, period=k % 120, phase=StepCommand.COMMAND,
                                                         v=0.25, omega=2.0, mac=list(mac)))
                        commands.publish(StepCommand(robot_id=StepCommand.OBSERVER, period=k % 120, stop=True,
                                                     phase=StepCommand.COMMAND, mac=list(mac)))
                        commands.publish(StepCommand(robot_id=StepCommand.OBSERVER, phase=StepCommand.LEAVE,
                                                     remove_ids=[1], mac=list(mac)))
                        batches.publish(StepCommands(period=k % 120, robot_ids=[0, 1, 2, 3], v=[0.25] * 4,
                                                     omega=[2.0] * 4, states_sent=[0] * 4, chirps_sent=[0] * 4,
                                                     deposits_sent=[0] * 4, link_count=[0] * 4, mac=list(mac)))
                        steps.publish(Step(period=k % 120, stop=True, mac=list(mac)))
                        steps.publish(Step(period=100000, robot_ids=[0], mac=list(mac)))
                        sent += 9
                    node.spin_until(lambda: False, 0.02)
        robot_logs = "".join(f.read_text() for f in sorted((out / "logs").glob("robot*.log")))
        return comparable(out / "result.json"), (out / "logs" / "world.log").read_text(), sent, robot_logs

    clean, _, _, _ = run(tmp_path / "clean", attack=False)
    attacked, world_log, sent, robot_logs = run(tmp_path / "attacked", attack=True)
    assert sent > 200, sent
    for res in (clean, attacked):
        res.pop("measurement_rejected")
    diff = differences(clean, attacked)
    assert not diff, f"the attack changed the run: {str(diff)[:2000]}"
    assert clean["sim_time"] >= 7.5 and not clean["died"], clean
    refused = re.search(r"refused by the swarm key: bad MAC (\d+), unsigned message (\d+)", world_log)
    assert refused and int(refused.group(1)) > 0 and int(refused.group(2)) > 0, world_log[-1500:]
    # the robots took the forged Steps and refused them (their summaries count them by reason)
    assert "unsigned message" in robot_logs and "bad MAC" in robot_logs, robot_logs[-1500:]


def test_misshaped_step_commands_batches_are_rejected_whole_and_counted(ros_env, tmp_path):
    """Without a key, a process's StepCommands whose arrays do not line up (a v short, link counts that do
    not add up, 17 links for one robot) are used not at all, and an entry under the observer's id or with a
    speed that is not finite is dropped: the run ends normally and the world's summary counts each."""
    from collabots_msgs.msg import StepCommands

    from collabots_ros.nodes.lockstep import BATCH_TOPIC, COMMAND_QOS
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "collabots_ros.swarm", "--scenario", "small", "--robots", "4", "--duration", "6",
           "--seed", "3", "--out", str(out), "--domain-id", ros_env["ROS_DOMAIN_ID"], "--quiet", "--no-markers",
           "--no-plots", "--nodes-per-process", "2"]
    four = dict(states_sent=[0] * 4, chirps_sent=[0] * 4, deposits_sent=[0] * 4)
    bad = [StepCommands(period=3, robot_ids=[0, 1, 2, 3], v=[0.25] * 3, omega=[2.0] * 4, link_count=[0] * 4, **four),
           StepCommands(period=3, robot_ids=[0, 1, 2, 3], v=[0.25] * 4, omega=[2.0] * 4, link_count=[1, 0, 0, 0],
                        **four),
           StepCommands(period=3, robot_ids=[0], v=[0.25], omega=[2.0], link_count=[17], link_other=[1] * 17,
                        link_attach=[True] * 17, link_hinge=[False] * 17, states_sent=[0], chirps_sent=[0],
                        deposits_sent=[0]),
           StepCommands(period=10 ** 6, robot_ids=[0xFFFFFFFF, 900], v=[0.1, math.nan], omega=[0.0, math.inf],
                        link_count=[0, 0], states_sent=[0, 0], chirps_sent=[0, 0], deposits_sent=[0, 0])]
    with probe_node(ros_env, "misshaper") as node:
        pub = node.create_publisher(StepCommands, BATCH_TOPIC, COMMAND_QOS)
        with launched(cmd, ros_env) as proc:
            while proc.poll() is None:
                for m in bad:
                    pub.publish(m)
                node.spin_until(lambda: False, 0.05)
    res = json.loads((out / "result.json").read_text())
    assert res["sim_time"] >= 5.5 and not res["died"], res
    world_log = (out / "logs" / "world.log").read_text()
    rejected = re.search(r"world: (\d+) drive commands rejected", world_log)
    assert rejected and int(rejected.group(1)) >= 5, world_log[-1500:]
    assert "step_commands raised" not in world_log, world_log[-3000:]  # refused by the checks, not by an error
