"""An attacker on the swarm's domain chirps a fake target and an absurd meeting point over real DDS: from
an id no robot hears (900, the hijack of issue 13) and under a real robot's id. Neither robot adopts the
fake target (their own RobotStates say so) and every fake chirp is counted, under the reason its kind is
refused for (the robots' summaries, by reason)."""
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus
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


def start_world_and_two_robots(procs, ros_env, *robot_args: str, lockstep: bool = False) -> list:
    """The world of SCENARIO and robots 0 and 1, slowed to a crawl so that they stay within comm_range.
    Free-running by default: the attacks here stamp their messages with the wall clock and send best-effort
    poses, which lockstep refuses before the checks (docs/lockstep.md); the checks are the same in both."""
    ls = f"lockstep:={'true' if lockstep else 'false'}"
    procs.start("world", [sys.executable, "-m", "collabots_ros.nodes.world", "--ros-args", "-p",
                          f"scenario:={SCENARIO}", "-p", "real_time_factor:=1.0", "-p", "wait_for_robots:=60.0",
                          "-p", ls], env=ros_env)
    return [procs.start(f"robot_{i}", [sys.executable, "-m", "collabots_ros.nodes.robot", "--ros-args",
                                       "-p", f"robot_id:={i}", "-r", f"__ns:=/robot_{i}", "-p", "comm_range:=1.0",
                                       "-p", "arena_width:=10.0", "-p", "arena_height:=10.0", "-p", ls, *robot_args,
                                       "-p", "max_speed:=0.005", "-p", "wander_speed:=0.005",
                                       "-p", "congregate_speed:=0.005", "-p", "pso_v_max:=0.005"], env=ros_env)
            for i in range(2)]


@pytest.mark.timeout(120)
def test_fake_chirps_over_dds_are_rejected_and_counted(ros_env, procs):
    from rclpy.duration import Duration
    from summary import rejections

    from collabots_ros.nodes.robot_swarm import EVENT_QOS, POSE_QOS
    robots = start_world_and_two_robots(procs, ros_env)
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
        # the attacker's own /swarm/pose reader may match robot 1 after the robots matched each other
        assert node.spin_until(lambda: 1 in pos, 30), "the attacker never saw robot 1's pose"
        before = {i: s[-1].rejected for i, s in status.items()}
        t0, seq, acked = time.monotonic(), 0, 0
        while time.monotonic() - t0 < ATTACK_S:
            seq += 1
            x1, y1 = pos[1]
            for m in (fake(900, Chirp.TARGET_FOUND, 1.2, 1.0, *FAKE, seq),  # nobody hears 900
                      fake(900, Chirp.ASSEMBLE, 1.2, 1.0, -406.0, 1.0, seq, r=0.0),
                      fake(1, Chirp.TARGET_FOUND, x1 - 0.5, y1 - 0.3, *FAKE, seq),  # robot 1's id, elsewhere
                      fake(1, Chirp.ASSEMBLE, x1, y1, -406.0, 1.0, seq, r=0.0)):  # robot 1's id and place
                m.header.stamp = node.get_clock().now().to_msg()
                pub.publish(m)
            # reliable: acknowledged by both robots' readers, so each robot has every fake of the round
            acked += pub.wait_for_all_acked(Duration(seconds=5))
            node.spin_until(lambda: False, 0.1)
        n0 = len(status[0])
        node.spin_until(lambda: len(status[0]) >= n0 + 2, 10)
        after = {i: s[-1].rejected for i, s in status.items()}
    assert all(r.alive() for r in robots), [r.log_tail() for r in robots]
    fakes = [t for t in targets if math.hypot(t[1] - FAKE[0], t[2] - FAKE[1]) < 1.0]
    assert not fakes, f"adopted the fake target: {fakes[:5]}"
    assert acked == seq, f"only {acked} of {seq} rounds acknowledged"
    for r in robots:
        procs.stop(r)  # the summaries count by reason
    counted = {i: rejections(r.log_path.read_text(), i) for i, r in enumerate(robots)}
    # each robot counts every fake under its kind's reason: robot 0 900's two kinds (nobody hears 900) and robot
    # 1's two forgeries (a place robot 1's RobotState contradicts; a meeting point off the arena); robot 1 drops
    # its own id's unread (an echo) and counts 900's
    want = {0: {"chirp sender not heard on /swarm/pose": 2 * seq, "chirp sender not where its RobotState says": seq,
                "meeting point outside the arena": seq},
            1: {"chirp sender not heard on /swarm/pose": 2 * seq}}
    for i in (0, 1):
        for reason, n in want[i].items():
            assert counted[i].get(reason, 0) >= n, (i, reason, n, counted[i])
        assert after[i] - before[i] >= sum(want[i].values()), (i, before, after, want[i])


# --- with a swarm key: the consistent spoofer, forgeries, replays and a seeded fuzz, all refused ----------
KEYED_ATTACK_S = 8.0
SPOOFERS = {900: (1.3, 1.2), 901: (1.3, 0.8)}  # between the robots, in both their ranges and filter boxes


def spoof_state(rid, x, y, stamp):
    """A RobotState that passes every plausibility check: a robot on the fake target's disc, telling where
    it is. Without a key this is what made two such ids 'independent confirmation' of the fake target."""
    m = RobotState(robot_id=rid, x=x, y=y, layer=RobotState.LAYER_PERIMETER, fitness=0.9, best_x=x, best_y=y,
                   best_fitness=0.9, on_target=True, target_known=True, target_x=FAKE[0], target_y=FAKE[1],
                   target_radius=0.3, perimeter_angle=math.nan, heading_vote=math.nan)
    m.header.stamp, m.header.frame_id = stamp, "world"
    m.pose.position.x, m.pose.position.y, m.pose.orientation.w = x, y, 1.0
    return m


class Fuzz:
    """Seeded malformed swarm messages: random ids (real ones too), kinds, NaN and absurd values, random
    lengths, random macs of random length; positions inside the robots' filter boxes, so DDS delivers them."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def number(self):
        r = self.rng
        return float(r.choice([math.nan, math.inf, -1e300, -1.0, 0.0, 0.5, 1.0, 2.0, 1e9, r.normal()]))

    def mac(self) -> bytes:
        return self.rng.bytes(int(self.rng.choice([0, 1, 16, 31, 32, 32, 32])))

    def sender(self) -> int:
        return int(self.rng.choice([0, 1, 900, 1023, 1024, int(self.rng.integers(0, 2**32))]))

    def where(self):
        return 1.3 + float(self.rng.uniform(-0.2, 0.2)), 1.0 + float(self.rng.uniform(-0.2, 0.2))

    def chirp(self, seq: int) -> Chirp:
        r, (x, y) = self.rng, self.where()
        s = self.sender()
        m = Chirp(sender_id=s, x=x, y=y, origin_id=int(r.choice([s, self.sender()])), seq=seq,
                  kind=int(r.integers(0, 6)), target_radius=self.number(), strength=self.number(),
                  hops=int(r.integers(0, 256)))
        m.target.x, m.target.y = self.number(), self.number()
        m.mac = self.mac()
        return m

    def deposit(self, seq: int) -> PheromoneDeposit:
        r, (x, y) = self.rng, self.where()
        n = int(r.choice([0, 1, 5, 50, 1024]))
        m = PheromoneDeposit(sender_id=self.sender(), x=x, y=y, seq=seq, deposit_id=f"{int(r.integers(0, 2**32))}:{seq}",
                             path=r.integers(0, 2**32, n, dtype=np.uint64).tolist(),
                             edge_from=r.integers(0, 400, n).tolist(), edge_to=r.integers(0, 400, n).tolist(),
                             amounts=[self.number() for _ in range(n)], hops=int(r.integers(0, 65536)))
        m.mac = self.mac()
        return m

    def state(self, stamp) -> RobotState:
        x, y = self.where()
        m = spoof_state(self.sender(), x, y, stamp)
        m.velocity.linear.x, m.fitness, m.best_x = self.number(), self.number(), self.number()
        m.mac = self.mac()
        return m


@pytest.mark.timeout(150)
def test_keyed_swarm_drops_every_spoofed_forged_replayed_and_fuzzed_message(ros_env, procs, tmp_path):
    """Robots with a swarm key; an attacker without it runs the consistent-RobotState spoofer (ids 900 and
    901 on the fake target, confirming each other's TARGET_FOUND), replays the robots' own signed states
    after the replay window, and floods seeded fuzz (malformed fields, random macs) and raw garbage and
    oversized samples. Both robots stay alive and active, still hear each other, never hear 900/901, never
    adopt the fake target, and count every reliable attack message they received (acknowledged by both
    robots' readers) as rejected, under its reason: "unsigned message" without a mac, "bad MAC" with one."""
    from summary import Acked, rejections
    from test_runtime_flood import attack_payloads

    from collabots_ros.trust import signing
    from collabots_ros.nodes.robot_swarm import EVENT_QOS, POSE_QOS
    from collabots_ros.trust.swarm_key import STATE, SwarmKey
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    swarm_key = SwarmKey.from_file(key)
    raw = attack_payloads()
    robots = start_world_and_two_robots(procs, ros_env, "-p", f"swarm_key_file:={key}", "-p", "swarm_key_window:=2.0")
    status: dict[int, list[RobotStatus]] = {0: [], 1: []}
    targets: list[tuple[int, float, float]] = []
    # each robot's own signed states as they came (wall time, state), replayed 3 wall s later: about the robots'
    # 2 s window past them (real_time_factor 1; slower under load), from near where the sender is now
    genuine: dict[int, list[tuple[float, RobotState]]] = {0: [], 1: []}
    own_states = {0: 0, 1: 0}

    def on_state(m: RobotState) -> None:
        # the robots' own states are the ones that verify (the attacker's fuzz uses their ids too)
        if m.robot_id not in own_states or not swarm_key.verifies(STATE, signing.state_signed(m), bytes(m.mac)):
            return
        own_states[m.robot_id] += 1
        genuine[m.robot_id].append((time.monotonic(), m))
        del genuine[m.robot_id][:-100]
        if m.target_known:
            targets.append((m.robot_id, m.target_x, m.target_y))

    fuzz = Fuzz(13)
    sent = {0: 0, 1: 0}  # reliable (chirp, deposit) attack messages each robot must have counted
    with probe_node(ros_env, "attacker") as node:
        for i in (0, 1):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", status[i].append, 10)
        node.create_subscription(RobotState, "/swarm/pose", on_state, POSE_QOS)
        chirp_pub = node.create_publisher(Chirp, "/swarm/chirp", EVENT_QOS)
        dep_pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)
        raw_pub = node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)  # its megabytes hold up no ack
        pose_pub = node.create_publisher(RobotState, "/swarm/pose", POSE_QOS)
        assert node.spin_until(lambda: all(s and (1 - i) in s[-1].heard for i, s in status.items()), 90), \
            "the robots with the key never heard each other"
        node.spin_until(lambda: False, 1.0)  # the attacker's writers match the robots' readers
        before = {i: s[-1] for i, s in status.items()}
        states_before = dict(own_states)
        t0, seq = time.monotonic(), 0
        replayed = {0: 0, 1: 0}
        acked = Acked([chirp_pub, dep_pub])

        def reliable(pub, m) -> None:
            pub.publish(m)
            acked.sent(m)
            for i in sent:
                sent[i] += m.sender_id != i  # a robot drops its own id's messages uncounted

        while time.monotonic() - t0 < KEYED_ATTACK_S:
            seq += 1
            stamp = node.get_clock().now().to_msg()  # any stamp: nothing unsigned gets as far as the stamp check
            for rid, (x, y) in SPOOFERS.items():
                pose_pub.publish(spoof_state(rid, x, y, stamp))
                c = fake(rid, Chirp.TARGET_FOUND, x, y, *FAKE, seq)
                c.mac = fuzz.mac() if seq % 2 else b""  # forged or unsigned
                reliable(chirp_pub, c)
            reliable(chirp_pub, fuzz.chirp(seq))
            reliable(dep_pub, fuzz.deposit(seq))
            pose_pub.publish(fuzz.state(stamp))
            if seq % 10 == 0:
                for topic, pub in (("pheromone", raw_pub), ("pose", pose_pub)):
                    pub.publish(raw[topic][(seq // 10) % len(raw[topic])])
            for rid in (0, 1):  # each robot gets the other's old states (its own it skips unread)
                old = [m for t, m in genuine[rid] if time.monotonic() - t >= 3.0]
                if old:
                    pose_pub.publish(old[-1])
                    replayed[rid] += 1
            node.spin_until(lambda: False, 0.1)
        acked.settle()
        expected: dict[int, dict[str, int]] = {0: {}, 1: {}}  # robot -> reason -> messages it must count so
        for m in acked.credited:  # acknowledged by both robots' readers: each robot has every one to count
            reason = "bad MAC" if len(m.mac) else "unsigned message"
            for i in expected:
                if m.sender_id != i:
                    expected[i][reason] = expected[i].get(reason, 0) + 1
        n0 = len(status[0]), len(status[1])
        node.spin_until(lambda: len(status[0]) >= n0[0] + 3 and len(status[1]) >= n0[1] + 3, 15)
        after = {i: s[-1] for i, s in status.items()}
        states_after = dict(own_states)
    assert all(r.alive() for r in robots), [r.log_tail() for r in robots]
    for i in (0, 1):
        assert len(status[i]) >= n0[i] + 3, f"robot {i} stopped reporting"
        assert states_after[i] - states_before[i] >= KEYED_ATTACK_S, f"robot {i} stopped publishing its state"
        assert (1 - i) in after[i].heard and after[i].delivered > before[i].delivered, after[i]
        assert not set(SPOOFERS) & set(after[i].heard), f"robot {i} heard a spoofer: {after[i].heard}"
    fakes = [t for t in targets if math.hypot(t[1] - FAKE[0], t[2] - FAKE[1]) < 1.0]
    assert not fakes, f"adopted the fake target: {fakes[:5]}"
    assert acked.lost == 0, f"{acked.lost} reliable attack messages not acknowledged"
    for r in robots:
        procs.stop(r)
    counted = {i: rejections(r.log_path.read_text(), i) for i, r in enumerate(robots)}
    for i in (0, 1):
        assert sum(expected[i].values()) == sent[i], (expected[i], sent[i])
        for reason, n in expected[i].items():  # the raw garbage and the replays add other reasons
            assert counted[i].get(reason, 0) >= n, (i, reason, n, counted[i])
    assert min(replayed.values()) > 0, replayed
    for i in (0, 1):  # robot i took the other's replays: refused (outside the window, or older than its last)
        stale = counted[i].get("stamp outside the replay window", 0) + counted[i].get("replayed or reordered RobotState", 0)
        assert stale > 0, (i, replayed, counted[i])
    print(f"keyed attack: {seq} rounds, reliable attack messages {sent}, expected {expected}, counted {counted}, "
          f"replayed {replayed}, load {os.getloadavg()[0]:.1f}")


# --- without a key: a flood of well-typed messages with every field over its type's range -------------
FUZZ_S = 8.0
FUZZ_RATE = 200  # messages per second, over the three swarm topics
LEAD_S = 1.0  # sim s: the fakes' stamps ahead of the robots' newest state this reader has seen


def _would_reject(m, robot: tuple[int, tuple[float, float]], comm_range: float) -> str | None:
    """The reason robot (id, position) must count m as rejected for, or None: not its own echo, within range
    or unreadable there, and refused by the checks every robot makes (plausibility.*_reject_reason)."""
    from collabots_ros.trust.neighbourhood import Limits
    from collabots_ros.trust import plausibility
    rid, (x, y) = robot
    sender = m.robot_id if isinstance(m, RobotState) else m.sender_id
    if sender == rid or math.hypot(m.x - x, m.y - y) > comm_range:
        return None
    lim = Limits()
    if isinstance(m, Chirp):
        return plausibility.chirp_reject_reason(m, lim)
    if isinstance(m, RobotState):
        return plausibility.state_reject_reason(m, lim)
    return plausibility.deposit_reject_reason(m, 20 * 20, lim)


@pytest.mark.timeout(150)
def test_a_flood_of_well_typed_hostile_messages_kills_no_robot_and_each_fake_is_counted(ros_env, procs):
    """The fuzz that once killed every robot of a swarm (a deposit whose counters sat at their types' maximum,
    relayed), against robots in lockstep (the default): 8 s at up to 200 messages/s (at most 40 unacknowledged) of RobotState, Chirp and PheromoneDeposit from test/msg_fuzz.py, plus that
    deposit, each stamped a sim second ahead (held for that period, then checked). Both robots live on, keep
    publishing their RobotState, count every reliable fake they must refuse under the reason the checks give
    it, and name no callback error in their summaries."""
    from msg_fuzz import random_message
    from summary import Acked, rejections

    from collabots_ros.nodes import convert
    from collabots_ros.trust import signing
    from collabots_ros.nodes.robot_swarm import EVENT_QOS, LOCKSTEP_POSE_QOS, POSE_QOS
    robots = start_world_and_two_robots(procs, ros_env, lockstep=True)
    status: dict[int, list[RobotStatus]] = {0: [], 1: []}
    states: dict[int, float] = {}  # robot -> wall time of its last RobotState
    sim = {"t": 0.0, 0: (1.0, 1.0)}  # the latest stamp of the robots' own states; where robot 0 is

    def on_state(m: RobotState) -> None:
        # the robots' own: frame "world" (the fuzz's RobotStates, under ids 0 and 1 too, never use that frame)
        if m.robot_id in (0, 1) and m.header.frame_id == "world":
            states[m.robot_id] = time.monotonic()
            sim["t"] = max(sim["t"], signing.stamp_seconds(m))
            if m.robot_id == 0:
                sim[0] = (m.x, m.y)

    rng = np.random.default_rng(30)
    with probe_node(ros_env, "fuzzer") as node:
        for i in (0, 1):
            node.create_subscription(RobotStatus, f"/robot_{i}/status", status[i].append, 10)
        node.create_subscription(RobotState, "/swarm/pose", on_state, POSE_QOS)
        pubs = {RobotState: node.create_publisher(RobotState, "/swarm/pose", LOCKSTEP_POSE_QOS),
                Chirp: node.create_publisher(Chirp, "/swarm/chirp", EVENT_QOS),
                PheromoneDeposit: node.create_publisher(PheromoneDeposit, "/swarm/pheromone", EVENT_QOS)}
        assert node.spin_until(lambda: all(s and (1 - i) in s[-1].heard for i, s in status.items()), 90), \
            "the robots never heard each other"
        before = {i: s[-1].rejected for i, s in status.items()}
        sent, acked, last = 0, Acked(list(pubs.values())), 0.0
        t0 = time.monotonic()
        while time.monotonic() - t0 < FUZZ_S:
            for _ in range(FUZZ_RATE // 10):
                t = (RobotState, Chirp, PheromoneDeposit)[int(rng.integers(3))]
                m = random_message(t, rng, near=(1.1, 1.0))
                if t is PheromoneDeposit and rng.random() < 0.2:  # the deposit that killed them, valid but extreme
                    m = PheromoneDeposit(sender_id=1 + int(rng.integers(5)), x=1.2, y=1.0, deposit_id=f"7:{2**32 - 1}",
                                         seq=2**32 - 1, path=[0, 1], edge_from=[0], edge_to=[1], amounts=[0.5],
                                         hops=65535, relay_hops=0)
                # ahead of the robots: held for that period, then checked. Where this reader lags the
                # robots by more (a loaded machine), the stamp falls in a period already handed out and the
                # fake is refused before the checks, "stamped outside the lockstep periods"
                last = max(last, sim["t"] + LEAD_S)
                m.header.stamp = convert.to_time(sim["t"] + LEAD_S)
                pubs[t].publish(m)
                sent += 1
                acked.sent(_would_reject(m, (0, sim[0]), 1.0))  # all reliable; credited once acknowledged
            node.spin_until(lambda: False, 0.1)
        acked.settle()
        expected: dict[str, int] = {}  # reason -> reliable fakes robot 0 holds and must count under it
        for reason in filter(None, acked.credited):
            expected[reason] = expected.get(reason, 0) + 1
        assert node.spin_until(lambda: sim["t"] > last + 0.5, 90), "the robots stopped short of the fakes' periods"
        n0 = len(status[0])
        node.spin_until(lambda: len(status[0]) >= n0 + 2, 20)  # a summary of the periods the fakes were stamped for
        end = time.monotonic()
        node.spin_until(lambda: False, 1.5)
        fresh = {i: end - 1.0 <= states.get(i, -1.0) for i in (0, 1)}
    assert all(r.alive() for r in robots), [r.log_tail() for r in robots]
    assert all(fresh.values()), f"a robot stopped publishing its RobotState: {fresh}"
    assert acked.lost == 0 and len(acked.credited) == sent, (acked.lost, len(acked.credited), sent)
    assert sum(expected.values()) > 0.2 * sent, (expected, sent)
    for r in robots:
        procs.stop(r)
        assert "callback errors 0," in r.log_tail(5), r.log_tail(5)
    # every reliable fake robot 0 had to refuse is counted under the reason its checks give (chirps the
    # plausibility rules refuse, and fakes under real ids that robot 0 then judges by, add more)
    counted = rejections(robots[0].log_path.read_text(), 0)
    short = {reason: (n, counted.get(reason, 0)) for reason, n in expected.items() if counted.get(reason, 0) < n}
    late = counted.get("stamped outside the lockstep periods", 0)  # refused, under the earlier check
    assert sum(n - c for n, c in short.values()) <= late, \
        f"reasons counted short (expected, counted): {short}; all counted {counted}"


@pytest.mark.timeout(180)
def test_keyed_robots_refuse_a_late_replay_whose_original_they_never_took(ros_env, procs, tmp_path):
    """A chirp signed by robot 0 at sim t (recorded off the air, say) and replayed 3 s later, inside the
    5 s replay window, to robot 1, which never took the original: robot 1 has heard robot 0's RobotStates
    since, so the chirp is stale for its sender and refused; every such replay is counted under that reason."""
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from summary import Acked, rejections

    from collabots_ros.nodes import convert
    from collabots_ros.trust import signing
    from collabots_ros.nodes.robot_swarm import EVENT_QOS
    from collabots_ros.trust.swarm_key import SwarmKey
    key = tmp_path / "swarm.key"
    key.write_text("the swarm key of this test, 40 characters\n")
    swarm_key = SwarmKey.from_file(key)
    robots = start_world_and_two_robots(procs, ros_env, "-p", f"swarm_key_file:={key}")
    status: list[RobotStatus] = []
    clock: list = []
    with probe_node(ros_env, "replayer") as node:
        node.create_subscription(RobotStatus, "/robot_1/status", status.append, 10)
        node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock), qos_profile_sensor_data)
        chirp_pub = node.create_publisher(Chirp, "/swarm/chirp", EVENT_QOS)
        assert node.spin_until(lambda: bool(status) and 0 in status[-1].heard and clock, 90), "robot 1 never heard 0"
        node.spin_until(lambda: False, 1.0)  # the replayer's writer matches the robots' readers
        acked = Acked([chirp_pub])
        for seq in range(1, 21):
            now = clock[-1].sec + clock[-1].nanosec * 1e-9
            c = fake(0, Chirp.TARGET_FOUND, 1.0, 1.0, *FAKE, seq)  # robot 0's own place and id
            c.header.stamp = convert.to_time(now - 3.0)  # signed then, replayed now
            chirp_pub.publish(signing.sign(swarm_key, c))
            acked.sent(c)
            node.spin_until(lambda: False, 0.1)
        acked.settle()
    for r in robots:
        procs.stop(r)
    assert len(acked.credited) >= 15, (len(acked.credited), acked.lost)
    counted = rejections(robots[1].log_path.read_text(), 1)
    assert counted.get("stale for its sender", 0) == len(acked.credited), counted
