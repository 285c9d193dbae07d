"""A robot node's swarm I/O: what it says on /swarm/pose, /swarm/chirp and /swarm/pheromone (signed with the
swarm key, counted for lockstep), what it takes from its neighbours there (through the neighbour filter of
collabots_ros.nodes.filtered, then collabots_ros.trust's checks, each refusal counted by reason), and its
link requests to the world. Part of nodes/robot.py's RobotNode."""
from __future__ import annotations

from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, RobotStatus
from collabots_msgs.srv import Link
from geometry_msgs.msg import Twist
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from collabots_ros import wire
from collabots_ros.behaviour.perception import ChirpHeard, Neighbour
from collabots_ros.nodes import convert
from collabots_ros.nodes.filtered import FanOut, Topic
from collabots_ros.nodes.moving_filter import MovingFilter
from collabots_ros.trust import plausibility, signing
from collabots_ros.trust.neighbourhood import SeenChirps

SWARM_POSE, SWARM_CHIRP, SWARM_PHEROMONE = wire.TOPICS
# pose is a stream (latest wins); chirps and deposits are events, delivered reliably
POSE_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
EVENT_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# lockstep: every RobotState counts (a receiver waits for all of them), so the pose stream is reliable too
LOCKSTEP_POSE_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


# the last RobotState checked in this process: [message, (now, limits), reject reason, Neighbour or None]
_STATE_MEMO: list = [None, None, None, None]


class RobotSwarm:
    """The swarm side of RobotNode: its publishers, its filtered swarm subscriptions and their callbacks."""

    def _open_swarm(self, fanout: FanOut | None, poll: bool, sub_events, pub_events) -> None:
        """The publishers, then the neighbour filter (nothing is heard before the first odometry gives the box
        its centre)."""
        g = self.guard.wrap

        def publisher(msg_type, topic: str, qos):
            return self.create_publisher(msg_type, topic, qos, event_callbacks=pub_events)
        self.cmd_pub = publisher(Twist, "cmd_vel", 10)
        self.status_pub = publisher(RobotStatus, "status", 10)
        self.pose_pub = publisher(RobotState, SWARM_POSE, LOCKSTEP_POSE_QOS if self.lockstep else POSE_QOS)
        self.chirp_pub = publisher(Chirp, SWARM_CHIRP, EVENT_QOS)
        self.deposit_pub = publisher(PheromoneDeposit, SWARM_PHEROMONE, EVENT_QOS)
        # the neighbour filter (collabots_ros.nodes.filtered): nothing is heard before the first odometry
        # gives the box its centre
        topics = [Topic(RobotState, SWARM_POSE, g(self._on_state), LOCKSTEP_POSE_QOS if self.lockstep else POSE_QOS),
                  Topic(Chirp, SWARM_CHIRP, g(self._on_chirp), EVENT_QOS),
                  Topic(PheromoneDeposit, SWARM_PHEROMONE, g(self._on_deposit), EVENT_QOS)]
        if self.use_filter:
            self.swarm = MovingFilter(self, topics, self.box, on_reject=self.hood.reject, on_outside=self.hood.outside,
                                      poll=poll, own_id=self.robot_id)
        else:
            self.swarm = (fanout or FanOut()).join(self, topics, self.box, on_reject=self.hood.reject,
                                                   on_outside=self.hood.outside, event_callbacks=sub_events,
                                                   poll=poll, own_id=self.robot_id)
        self.chirps_seen = SeenChirps()  # the overlap of the old and the new filter delivers twice

        self.neighbours: dict[int, Neighbour] = {}
        self.chirps: list[ChirpHeard] = []
        self.last_action = None

    def _now(self) -> float:
        if self.lock_t is not None:
            return self.lock_t
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self):
        return convert.to_time(self.lock_t) if self.lock_t is not None else self.get_clock().now().to_msg()

    def _send(self, kind: int, msg) -> None:
        """Sign and publish a swarm message (0 RobotState, 1 Chirp, 2 PheromoneDeposit), counted for lockstep."""
        (self.pose_pub, self.chirp_pub, self.deposit_pub)[kind].publish(signing.sign(self.swarm_key, msg))
        self.sent[kind] += 1

    def _heard(self, sender: int, reason: str | None, x: float, y: float, now: float, state: bool = False) -> bool:
        """Counts the message: rejected (why), out of range, or delivered (True). Only a RobotState makes
        its sender heard: a chirp or deposit names a sender it may not be."""
        if reason:
            self.hood.reject(reason)
            return False
        return self.hood.in_range(sender, x, y, *convert.odom_xy(self.odom), now, hear=state)

    def _on_state(self, m: RobotState) -> None:
        if m.robot_id == self.robot_id:
            return
        now = self._now()
        if (auth := signing.auth_reject_reason(self.swarm_key, self.freshness, m, now)) == "":
            return  # the same RobotState through the old and the new filter
        # the nodes of a process are handed one message object in turn: its check and its Neighbour (frozen)
        # are made once for all of them (at 200 robots each state reaches about 9 nodes of its process)
        key = (now, self.limits)
        memo = _STATE_MEMO
        if memo[0] is not m or memo[1] != key:
            memo[:] = [m, key, plausibility.state_reject_reason(m, self.limits), None]
        if self._heard(m.robot_id, auth or memo[2], m.x, m.y, now, state=True):
            if memo[3] is None:
                memo[3] = convert.neighbour_from_state(m, now, self.limits.max_robot_id)
            self.neighbours[m.robot_id] = memo[3]

    def _on_chirp(self, m: Chirp) -> None:
        if m.sender_id == self.robot_id:
            return
        now = self._now()
        reason = signing.auth_reject_reason(self.swarm_key, self.freshness, m, now) or plausibility.chirp_reject_reason(m, self.limits)
        if (self._heard(m.sender_id, reason, m.x, m.y, now)
                and self.chirps_seen.first(convert.chirp_key(m), now)):
            self.chirps.append(convert.chirp_heard(m, now))

    def _on_deposit(self, m: PheromoneDeposit) -> None:
        if m.sender_id == self.robot_id:
            return
        now = self._now()
        reason = (signing.auth_reject_reason(self.swarm_key, self.freshness, m, now)
                  or plausibility.deposit_reject_reason(m, self.topomap.n_places, self.limits))
        if self._heard(m.sender_id, reason, m.x, m.y, now):
            dep = convert.deposit_from_msg(m)
            if self.pheromone.merge(dep) and self.odom is not None:  # exactly once per deposit_id; counted
                relay = self.plugin.heard_deposit(dep, list(m.path), int(m.relay_hops))
                if relay is not None:  # passed on with the hop count, to the own neighbours only
                    out = convert.deposit_msg(self.robot_id, *convert.odom_xy(self.odom), relay, list(m.path),
                                              self._stamp(), relay_hops=int(m.relay_hops) + 1)
                    self._send(2, out)

    def _request_link(self, other: int, attach: bool, hinge: bool) -> None:
        """Ask the world for a physical link (or its release); the answer goes back to layer 5."""
        key = (other, attach)
        if key in self._link_pending or not self.link_client.service_is_ready():
            return  # asked already, or the world's service is not matched yet: layer 5 asks again
        self._link_pending.add(key)

        def done(fut) -> None:
            self._link_pending.discard(key)
            res = fut.result() if fut.exception() is None else None
            ok = bool(res is not None and res.success)
            self.robot.links.result(other, attach, ok)
            self.get_logger().info(f"link {'attach' if attach else 'detach'} {self.robot_id}-{other}: "
                                   f"{'ok' if ok else (res.message if res is not None else fut.exception())}")

        # a ramp call's chain is hinged (it bends over the foot and the crest), a gap's is rigid (a beam)
        req = signing.sign_link(self.swarm_key, Link.Request(robot_a=self.robot_id, robot_b=other, attach=attach,
                                                             hinge=hinge, stamp=self._stamp()))
        self.link_client.call_async(req).add_done_callback(self.guard.wrap(done))

    def _publish_state(self) -> None:
        if self.odom is not None:
            self._send(0, convert.robot_state(self.robot_id, self.odom, self.light, self.last_action, self.on_target))
