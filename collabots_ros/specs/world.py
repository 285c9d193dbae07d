"""The world node's parameters, one table (pure: no rclpy): its own (scenario, pacing, rates, lockstep) and
the body/physics ones, WorldParams' fields. Each default is written once, here or in WorldParams; the node
(nodes/world.py), the launcher, config/world.yaml and docs/parameters.md take them from here.

real_time_factor is the world's pacing: sim s per wall s at most, 0 = as fast as the machine allows. The
launcher's --real-time-factor is the same value handed to the world, with this default.
"""
from __future__ import annotations

from collabots_ros.param_spec import ParamSpec, dataclass_specs, read_only
from collabots_ros.sim.world_params import WorldParams

RUNTIME_PARAMS = {"real_time_factor"}  # what `ros2 param set` changes on a running world; the rest is read-only
NODE_PARAMS: list[ParamSpec] = [
    ParamSpec("scenario", "default", None, None, "scenario name (config/scenarios/<name>.yaml) or a path"),
    ParamSpec("robot_count", 0, 0, 1024, "robots to spawn; 0 = the scenario's count"),
    ParamSpec("gui", False, None, None, "open the pybullet GUI (needs a display)"),
    ParamSpec("physics", "pybullet", None, None,
              "physics backend: pybullet (rigid bodies, everything) or kinematic (level discs in numpy, for very "
              "large swarms; no difficult zones or links: docs/simulation.md)"),
    ParamSpec("real_time_factor", 0.0, 0.0, 1000.0, "sim seconds per wall second at most; 0 = as fast as possible"),
    ParamSpec("duration", 0.0, 0.0, 1e7, "sim seconds to run, then exit; 0 = until stopped"),
    ParamSpec("seed", 0, 0, 2**31 - 1, "seed of the sensor noise"),
    ParamSpec("tick_rate", 50.0, 5.0, 1000.0, "Hz (sim); command application and sensor scheduling rate"),
    ParamSpec("clock_rate", 10.0, 1.0, 1000.0,
              "Hz (sim); /clock, at most tick_rate (robots' timers fire on it: keep it >= their control_rate)"),
    ParamSpec("odom_rate", 10.0, 0.1, 200.0, "Hz (sim); odometry per robot"),
    ParamSpec("proximity_rate", 10.0, 0.1, 200.0, "Hz (sim); proximity scan per robot"),
    ParamSpec("light_rate", 5.0, 0.1, 200.0, "Hz (sim); light sensor per robot"),
    ParamSpec("ground_rate", 5.0, 0.1, 200.0, "Hz (sim); ground (target area) sensor per robot"),
    ParamSpec("ground_truth_rate", 5.0, 0.1, 200.0, "Hz (sim); /world/ground_truth for the measurement"),
    ParamSpec("status_rate", 1.0, 0.1, 50.0, "Hz (sim); /world/status"),
    ParamSpec("wait_for_robots", 0.0, 0.0, 3600.0,
              "free-running: wall s to hold sim time at 0 until every robot has sent a cmd_vel; 0 = start at once"),
    ParamSpec("lockstep", True, None, None,
              "advance one control period only when every live robot has answered it (docs/lockstep.md): the same "
              "seed gives the same run whatever the load; false: free-running (robots on sim-time timers)"),
    ParamSpec("control_rate", 10.0, 0.5, 100.0, "Hz (sim); lockstep: periods per sim second (the robots' control_rate)"),
    ParamSpec("observers", 0, 0, 8,
              "lockstep: observers (the launcher's measurement) that answer every period with ground truth too"),
    ParamSpec("listeners", 0, 0, 64,
              "lockstep: processes besides the robots that subscribe to every swarm topic (a recorder, the markers "
              "node): the first period waits until every robot's writers have matched them too"),
    ParamSpec("truth_listeners", 0, 0, 64,
              "lockstep: processes besides the observer that subscribe to /world/ground_truth (a recorder, the markers "
              "node): the first period waits until the ground truth writer has matched them"),
    ParamSpec("lockstep_timeout", 60.0, 1.0, 3600.0,
              "lockstep: wall s without an answer from a live robot after which the run ends with an error naming it"),
    ParamSpec("start_timeout", 120.0, 1.0, 3600.0,
              "lockstep: wall s for every robot to be ready before the first period (else: an error naming them)"),
    ParamSpec("swarm_key_file", "", None, None,
              "the robots' swarm key file (docs/security.md): with it, run-time parameter changes are refused"),
]
WORLD_NODE_PARAMS: list[ParamSpec] = read_only(NODE_PARAMS, {s.name for s in NODE_PARAMS} - RUNTIME_PARAMS)
NODE_DEFAULTS: dict = {s.name: s.default for s in WORLD_NODE_PARAMS}

# the physics/body parameters are WorldParams' fields, same names; the world is built from them at start-up
# (sim/world_params.py holds the dataclass without pybullet, so the launcher's command line loads none)
PHYSICS_PARAMS: list[ParamSpec] = read_only(dataclass_specs(WorldParams, note="body/physics (docs/simulation.md)"))
DEFAULTS: dict = {s.name: s.default for s in WORLD_NODE_PARAMS + PHYSICS_PARAMS}
