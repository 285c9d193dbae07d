"""The markers node: what the swarm does, drawn for RViz and Foxglove. An onlooker: it reads the world's
ground truth and what robots broadcast, and takes no part in any robot's decisions.

    ros2 run collabots_ros markers --ros-args -p scenario:=default --params-file config/markers.yaml

Publishes visualization_msgs/MarkerArray on /swarm/markers (frame `world`, throttled by sim time);
listens to /world/ground_truth, and to /swarm/pose, /swarm/chirp, /swarm/pheromone, which it takes at each
ground truth. Drawing: collabots_ros.viz.
"""
from __future__ import annotations

import sys

import rclpy
from collabots_msgs.msg import Chirp, PheromoneDeposit, RobotState, SwarmGroundTruth
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from collabots_ros.config_paths import find_scenario
from collabots_ros.node_params import ParameterError, declare_all, swarm_key_param
from collabots_ros.nodes.guard import CallbackGuard
from collabots_ros.nodes.polled import Polled, polled_subscription, take_each
from collabots_ros.sim.scenario import ScenarioError, load_scenario
from collabots_ros.specs.markers import MARKERS_PARAMS
from collabots_ros.trust.signing import auth_reject_reason
from collabots_ros.trust.swarm_key import Freshness
from collabots_ros.viz.markers import Look, MarkerSchedule, SwarmMarkers, ring_radius
from collabots_ros.viz.swarm_view import SwarmView

MARKERS_TOPIC = "/swarm/markers"
# best effort: compatible with the reliable and the best-effort publishers of every input
INPUT_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
# the robots' messages are taken at each ground truth (polled): a wake of the executor for each of them cost
# more than drawing (at 200 robots 0.5 ms of CPU a message, half the node's); the history holds what 1000
# robots send between two ground truths
SWARM_INPUT_QOS = QoSProfile(depth=8192, reliability=ReliabilityPolicy.BEST_EFFORT)
MARKERS_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)


def _t(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


class MarkersNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("markers", **node_kwargs)
        p = declare_all(self, MARKERS_PARAMS)
        try:
            scenario = load_scenario(find_scenario(p["scenario"]))
        except (ScenarioError, FileNotFoundError) as e:
            raise ParameterError(str(e)) from None
        self.view = SwarmView(scenario.arena.width, scenario.arena.height, map_spacing=p["map_spacing"],
                              evaporation_period=p["evaporation_period"], chirp_lifetime=p["chirp_lifetime"])
        look = Look(robot_radius=p["robot_radius"], comm_range=p["comm_range"],
                    show_comm_range=p["show_comm_range"], pheromone_threshold=p["pheromone_threshold"])
        ring = ring_radius(scenario, p["robot_radius"], p["ring_margin"], p["perimeter_radius"])
        self.drawing = SwarmMarkers(scenario, ring, look, MarkerSchedule(p["rate"], p["static_period"],
                                                                         p["pheromone_period"]))
        self.swarm_key = swarm_key_param(p["swarm_key_file"])  # with it, a forged or replayed message is not drawn
        self.freshness, self.now, self.unverified = Freshness(float(p["swarm_key_window"])), 0.0, 0
        self.pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, MARKERS_QOS)
        # an input that makes drawing fail is dropped and counted, never the end of the node
        self.guard = CallbackGuard(lambda text: self.get_logger().error(text) if self.context.ok() else None,
                                   running=self.context.ok)
        g = self.guard.wrap
        self.create_subscription(SwarmGroundTruth, "/world/ground_truth", g(self._on_truth), INPUT_QOS)
        group = Polled()
        self.inputs = [(polled_subscription(self, group, t, topic, SWARM_INPUT_QOS), t, g(cb))
                       for t, topic, cb in ((RobotState, "/swarm/pose", self._on_pose),
                                            (Chirp, "/swarm/chirp", self._on_chirp),
                                            (PheromoneDeposit, "/swarm/pheromone", self._on_deposit))]
        self.published = 0

    def _verified(self, m) -> bool:
        reason = auth_reject_reason(self.swarm_key, self.freshness, m, self.now)
        self.unverified += bool(reason)
        return reason is None

    def take_inputs(self) -> None:
        """What the robots sent since the last ground truth, in arrival order per topic."""
        for sub, msg_type, callback in self.inputs:
            take_each(sub, msg_type, callback, self._malformed)

    def _malformed(self) -> None:
        self.view.rejected += 1

    def _on_truth(self, m: SwarmGroundTruth) -> None:
        self.take_inputs()  # checked against the time of the last ground truth, as they arrived after it
        self.now = max(self.now, _t(m.header))
        self.view.update_truth(_t(m.header), list(m.robot_ids), list(m.x), list(m.y), list(m.yaw))
        markers = self.drawing.frame(self.view)
        if markers:
            self.pub.publish(MarkerArray(markers=markers))
            self.published += 1

    def _on_pose(self, m: RobotState) -> None:
        if not self._verified(m):
            return
        self.view.update_pose(m.robot_id, m.layer, list(m.links))

    def _on_chirp(self, m: Chirp) -> None:
        if not self._verified(m):
            return
        self.view.add_chirp(_t(m.header), m.x, m.y, m.origin_id, m.seq, m.hops, m.kind)

    def _on_deposit(self, m: PheromoneDeposit) -> None:
        if not self._verified(m):
            return
        self.view.add_deposit(m.deposit_id, m.sender_id, list(m.edge_from), list(m.edge_to), list(m.amounts),
                              m.hops)


def main(args: list[str] | None = None) -> int:
    from collabots_ros.nodes.shutdown import ros_init
    if (err := ros_init("markers", args=args)) is not None:
        print(err, file=sys.stderr)
        return 2
    node = None
    try:
        node = MarkersNode()
        rclpy.spin(node)
    except ParameterError as e:
        print(f"markers: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            print(f"markers: {node.published} marker arrays published, {node.view.rejected} inputs rejected, "
                  f"{node.unverified} refused by the swarm key, {node.guard.total} callback errors",
                  file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
