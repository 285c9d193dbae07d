"""Property-based fuzz: every swarm message type, every field over its type's full range (its extremes, NaN,
the infinities, arrays at their bounds; test/msg_fuzz.py), through a real robot node's callbacks (the raw
take's screen, then the checks, the pheromone merge, the relay's publish and a control tick) and the
measurement's. Nothing may raise: a callback error would be caught by the node's guard, and the guard must
count none, since every value is checked before it is used or published again. Cases tried:
docs/security.md ("Fuzzing").
"""
import itertools
import math

import numpy as np
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, SwarmGroundTruth, WorldStatus
from hypothesis import HealthCheck, given, settings
from msg_fuzz import mutated, random_message, strategy
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from ros_probe import robot_node

from collabots_ros.nodes.screen import screen
from collabots_ros.nodes.robot_swarm import SWARM_CHIRP, SWARM_PHEROMONE, SWARM_POSE

SWARM = [(RobotState, SWARM_POSE), (Chirp, SWARM_CHIRP), (PheromoneDeposit, SWARM_PHEROMONE)]


_SEQ = itertools.count(1)  # a fresh seq per draw: a repeated deposit id or chirp is a duplicate, never relayed


def valid_state() -> RobotState:
    m = RobotState(robot_id=3, x=1.3, y=1.1, layer=1, best_x=1.3, best_y=1.1, target_known=True, target_x=3.0,
                   target_y=3.0, target_radius=0.4, perimeter_angle=0.5, links=[4], heading_vote=0.1)
    m.header.frame_id, m.header.stamp.sec = "world", 3
    m.pose.position.x, m.pose.position.y, m.pose.orientation.w = 1.3, 1.1, 1.0
    return m


def valid_chirp() -> Chirp:
    m = Chirp(sender_id=3, x=1.3, y=1.1, origin_id=3, seq=next(_SEQ), kind=0, target_radius=0.4, strength=1.0, hops=0)
    m.header.frame_id, m.header.stamp.sec = "world", 3
    m.target.x, m.target.y = 3.0, 3.0
    return m


def valid_deposit() -> PheromoneDeposit:
    seq = next(_SEQ)
    m = PheromoneDeposit(sender_id=3, x=1.3, y=1.1, deposit_id=f"3:{seq}", seq=seq, path=[0, 1, 2], edge_from=[0, 1],
                         edge_to=[1, 2], amounts=[0.9, 0.81], hops=2, relay_hops=0)
    m.header.frame_id, m.header.stamp.sec = "world", 3
    return m


TEMPLATES = {RobotState: valid_state, Chirp: valid_chirp, PheromoneDeposit: valid_deposit}


EXAMPLES = 150  # wholly random messages per type and consumer
PER_FIELD_EXAMPLES = 25  # per field of each swarm message, the rest of it valid
_CHECKS = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.large_base_example,
           HealthCheck.function_scoped_fixture]
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=_CHECKS)
MEASURE_EXAMPLES = 150  # per type through the measurement
MEASURE = settings(max_examples=MEASURE_EXAMPLES, deadline=None, database=None, suppress_health_check=_CHECKS)
PER_FIELD = settings(max_examples=PER_FIELD_EXAMPLES, deadline=None, database=None, suppress_health_check=_CHECKS)


def _odom(x: float, y: float) -> Odometry:
    o = Odometry()
    o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.orientation.w = x, y, 1.0
    o.header.stamp.sec = 3
    return o


def test_every_field_of_every_swarm_message_through_a_robots_callbacks_raises_nothing(ros_env):
    """Each field of each swarm message in turn over its type's range (in an otherwise valid message, so that
    it reaches what lies behind the checks: the merge, the relay, the controller), then wholly random ones."""
    with robot_node(ros_env, "robot_id:=5", "arena_width:=6.0", "arena_height:=6.0") as node:
        node.odom = _odom(1.0, 1.0)
        node.swarm.update(1.0, 1.0)
        tried = {"n": 0}

        def feed(msg_type, topic, msg):
            screen(serialize_message(msg), msg_type, topic, [node.swarm])
            node._control()  # what was heard, through the controller and out again
            tried["n"] += 1

        def feeder(msg_type, topic):
            def run(msg):
                feed(msg_type, topic, msg)
            return run

        for msg_type, topic in SWARM:
            for name in msg_type.get_fields_and_field_types():
                PER_FIELD(given(mutated(TEMPLATES[msg_type], name, near=(1.0, 1.0)))(feeder(msg_type, topic)))()
            FUZZ(given(strategy(msg_type, near=(1.0, 1.0)))(feeder(msg_type, topic)))()
        fields = sum(len(t.get_fields_and_field_types()) for t, _ in SWARM)
        assert tried["n"] >= fields * PER_FIELD_EXAMPLES // 2 + len(SWARM) * EXAMPLES // 2, tried
        assert node.guard.total == 0, node.guard.errors
        h = node.hood
        # every sample was counted one way or another, and the fuzz reached what lies behind the checks
        assert h.delivered + h.rejected + h.out_of_range >= tried["n"] * 0.5
        assert h.rejected > 0 and h.delivered > 0 and node.stigmergy.counters.relayed > 0, \
            (h.rejected, h.delivered, node.stigmergy.counters.relayed)


def test_the_robot_relays_a_deposit_whose_counters_are_at_their_types_maximum(ros_env):
    """The deposit that killed every robot of a swarm: its counters at the top of their types; published again
    by the relay, each is clamped to its field."""
    with robot_node(ros_env, "robot_id:=5") as node:
        node.odom = _odom(1.0, 1.0)
        node.swarm.update(1.0, 1.0)
        sent = []
        node.deposit_pub.publish = sent.append  # what the relay would put on the wire
        m = PheromoneDeposit(sender_id=1, x=1.2, y=1.0, deposit_id="1:4294967295", seq=2**32 - 1, path=[0, 1],
                             edge_from=[0], edge_to=[1], amounts=[0.5], hops=65535, relay_hops=0)
        screen(serialize_message(m), PheromoneDeposit, SWARM_PHEROMONE, [node.swarm])
        assert node.guard.total == 0 and len(sent) == 1
        assert sent[0].seq == 2**32 - 1 and sent[0].relay_hops == 1 and sent[0].hops == 1
        for bad in ("abc", "1:5x", "1:-1", "1:4294967296", ":3"):
            m.deposit_id = bad
            screen(serialize_message(m), PheromoneDeposit, SWARM_PHEROMONE, [node.swarm])
        assert node.hood.reject_reasons.get("malformed deposit id (not <origin id>:<seq>)") == 5
        assert node.guard.total == 0


def test_a_callback_that_raises_is_counted_and_the_robot_spins_on(ros_env):
    """Any exception in a callback: caught, counted by reason, logged once with its traceback; spin() goes on."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    with robot_node(ros_env, "lockstep:=false") as node:  # free-running: its wall-clock tick is a timer
        def boom():
            raise RuntimeError("a bug in a sensor callback")
        node._take_sensors = boom  # the wall-clock tick reads the sensors while sim time stands at 0
        ex = SingleThreadedExecutor(context=node.context)
        ex.add_node(node)
        end = rclpy.clock.Clock().now().nanoseconds * 1e-9 + 1.8
        while rclpy.clock.Clock().now().nanoseconds * 1e-9 < end:
            ex.spin_once(timeout_sec=0.1)
        ex.remove_node(node)
        assert node.guard.errors.get("wall_tick raised RuntimeError", 0) >= 2  # every 0.5 s, and still spinning
        assert node.hood.reject_reasons["wall_tick raised RuntimeError"] == node.guard.errors["wall_tick raised RuntimeError"]
        assert "callback errors" in node.summary()


def test_a_lockstep_period_that_raises_is_counted_and_the_next_one_runs(ros_env):
    """Lockstep: the Step callback is guarded like every other; a period whose tick raises is dropped and
    counted, and the next Step is taken."""
    from collabots_msgs.msg import Step
    with robot_node(ros_env, "robot_id:=0", "lockstep_wait:=0.1") as node:
        calls = []

        def boom(k, t):
            calls.append(k)
            raise ValueError("a bug in the controller")
        node.lockstep_tick = boom
        step = node.guard.wrap(node.driver._on_step, "step")  # as the driver subscribed it
        for k in (0, 1):
            m = Step(period=k, robot_ids=[0], states_sent=[0], chirps_sent=[0], deposits_sent=[0])
            m.header.stamp.nanosec = k * 100_000_000
            step(m)
        assert calls == [0, 1] and node.guard.errors == {"step raised ValueError": 2}, (calls, node.guard.errors)


def test_every_swarm_and_world_message_through_the_measurement_raises_nothing(ros_env):
    import rclpy

    from collabots_ros.core.topomap import TopologicalMap
    from collabots_ros.nodes.measure import MeasureNode, Topology
    topomap = TopologicalMap.grid(0.0, 0.0, 6.0, 6.0, 0.5)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = MeasureNode(Topology(3.0, 3.0, 1.0, 0.1, 0.5, v_max=0.2), 0.8, n_places=topomap.n_places, context=ctx)
    try:
        node.bodies.update(range(12))
        handlers = {RobotState: node._on_pose, PheromoneDeposit: node._on_deposit, SwarmGroundTruth: node._on_truth,
                    WorldStatus: node._on_status}
        tried = {"n": 0}

        def taker(t):
            def run(msg):
                handlers[t](msg)
                tried["n"] += 1
            return run

        for t in handlers:
            MEASURE(given(strategy(t, near=(3.0, 3.0)))(taker(t)))()
        rng = np.random.default_rng(5)
        for _ in range(200):  # valid ids among them, so that poses and deposits get past the id checks
            m = random_message(RobotState, rng, near=(3.0, 3.0))
            m.robot_id = int(rng.integers(12))
            node._on_pose(m)
        # the end-of-run outputs drawn from what it took: every place it holds is a place of the map
        for i, j in node.m.pheromone.as_dict():
            topomap.position(i), topomap.position(j)
        assert all(math.isfinite(s.delta) for s in node.m.samples)
        assert tried["n"] >= len(handlers) * MEASURE_EXAMPLES // 2 and node.rejected
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
