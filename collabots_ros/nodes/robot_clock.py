"""When a robot node decides: free-running, on sim-time timers watched by a wall-clock tick that makes dead
timers anew; in lockstep, when the process's LockstepDriver (collabots_ros.nodes.lockstep) hands it a period's
sensor frame and asks for its command. Either way one control period is `_decide`. Part of nodes/robot.py's
RobotNode."""
from __future__ import annotations

import math

from collabots_msgs.msg import SensorFrame, StepCommand
from rclpy.clock import Clock, ClockType

from collabots_ros.nodes import convert
from collabots_ros.nodes.lockstep import LockstepDriver
from collabots_ros.trust.neighbourhood import drop_stale

WALL_PERIOD = 0.5  # wall s between the steady-clock ticks (watchdog; sensors while sim time is 0)
STALL_SIM_S = 2.0  # sim s without a control tick that mean dead timers (at least 20 control periods)


class RobotClock:
    """The control side of RobotNode: its periods, its timers or its lockstep driver, and one control period."""

    def _start_clock(self, p: dict, driver: LockstepDriver | None) -> None:
        g = self.guard.wrap
        # RobotState goes out from the control tick when it is not faster than the control (one timer less
        # for the executor to wake for); a faster state_rate gets its own timer
        self.control_period, self.state_period = 1.0 / float(p["control_rate"]), 1.0 / float(p["state_rate"])
        self.state_in_tick = self.state_period >= self.control_period - 1e-9
        self.state_due = 0.0  # sim time the next RobotState is due at (state_in_tick)
        self.periods = {self._control: self.control_period,
                        **({} if self.state_in_tick else {self._publish_state: self.state_period}),
                        self._publish_status: 1.0 / float(p["status_rate"]),
                        self.pheromone.evaporate: float(p["evaporation_period"])}
        self.timers_made = 0  # sets of timers created: 1, plus one per re-creation by the watchdog
        self.last_tick = math.nan  # sim time of the last control tick
        self.timers_made_at = math.nan  # sim time the timers were last made at
        self.stalled = 0  # wall ticks in a row that saw sim time run on without a control tick
        if self.lockstep:  # the world's Step is the only timer: the driver ticks this node
            self.due = {"status": 0.0, "evaporate": float(p["evaporation_period"])}
            self.driver = driver or LockstepDriver(self.control_period, float(p["lockstep_wait"]))
            self.driver.join(self, self.swarm.fanout)
        else:
            self._make_timers()
            # a wall-clock (steady) tick: the timer watchdog, and the sensors' reading while sim time stands at 0
            self.wall_timer = self.create_timer(WALL_PERIOD, g(self._wall_tick),
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _make_timers(self) -> None:
        for t in getattr(self, "_timers_own", []):
            self.destroy_timer(t)
        self._timers_own = [self.create_timer(period, self.guard.wrap(cb)) for cb, period in self.periods.items()]
        self.timers_made += 1
        self.timers_made_at = self._now()

    def _wall_tick(self) -> None:
        """Every WALL_PERIOD wall s. Sim-time timers created before /clock ran were seen, rarely (1 robot of
        12 in one demo run), never to fire while the executor went on serving everything else: the robot sat
        silent. Sim time run on by more than STALL_SIM_S with no control tick, seen at two wall ticks in a row
        (a starved process runs its due timers in the same executor pass as the clock), means the timers are
        dead, not late: make them anew."""
        now = self._now()
        if now <= 0.0:
            if self.sensors:
                self._take_sensors()  # odometry stamped 0: tells a world holding its clock that we are up
            return
        since = now - max(x for x in (self.last_tick, self.timers_made_at, 0.0) if not math.isnan(x))
        self.stalled = self.stalled + 1 if since > max(STALL_SIM_S, 20 * self.control_period) else 0
        if self.stalled >= 2 and self.timers_made < 10:
            self.get_logger().warning(f"no control tick since sim {self.last_tick:.1f} s while sim time ran on to "
                                      f"{now:.1f} s: making the timers anew")
            self.stalled = 0
            self._make_timers()

    def _take_inputs(self) -> None:
        """poll_inputs: what arrived since the last tick, through the same callbacks as when it wakes us."""
        if self.polled is not None:
            self._take_sensors()  # odometry first: it moves the box the swarm messages are screened on
            if self.swarm.started:
                self.swarm.poll()

    def _control(self) -> None:
        """Free-running: the sim-time control timer."""
        self._take_inputs()
        action = self._decide(self._now())
        if action is None:
            return
        self.cmd_pub.publish(convert.twist(action.v, action.omega))
        for other, attach, hinge in self.robot.links.take():
            self._request_link(other, attach, hinge)

    # --- lockstep (collabots_ros/nodes/lockstep.py drives these) --------------------------------
    def lockstep_frame(self, f: SensorFrame | None, t: float) -> None:
        """The period's sensors (None: the frame did not come; the last readings stand)."""
        self.lock_t = t
        if f is None:
            return
        stamp = convert.to_time(t)
        self.odom = convert.odometry(self.robot_id, stamp, f.x, f.y, f.yaw, f.vx, f.vy, f.omega)
        if f.fresh & SensorFrame.PROXIMITY:
            self.scan = convert.frame_scan(f)
        if f.fresh & SensorFrame.LIGHT:
            self.light = f.light if math.isfinite(f.light) else 0.0
        if f.fresh & SensorFrame.GROUND:
            self.on_target = bool(f.ground)
            self.cliff = float(f.cliff) if math.isfinite(f.cliff) and f.cliff >= 0.0 else math.nan
        x, y = f.x, f.y
        if math.isfinite(x) and math.isfinite(y):
            self.swarm.update(x, y)
        for other, attach, ok in zip(f.link_other, f.link_attach, f.link_ok):
            self.robot.links.result(int(other), bool(attach), bool(ok))
            self.get_logger().info(f"link {'attach' if attach else 'detach'} {self.robot_id}-{other}: "
                                   f"{'ok' if ok else f.link_message or 'refused'}")

    def lockstep_tick(self, k: int, t: float) -> StepCommand:
        """Period k: decide, say what neighbours must hear, and answer the world."""
        self.lock_t = t
        action = self._decide(t)
        cmd = StepCommand(robot_id=self.robot_id, period=k, phase=StepCommand.COMMAND)
        if action is not None:
            cmd.v, cmd.omega = float(action.v), float(action.omega)
            reqs = self.robot.links.take()[:16]
            if reqs:
                cmd.link_other = [o for o, _, _ in reqs]
                cmd.link_attach = [a for _, a, _ in reqs]
                cmd.link_hinge = [h for _, _, h in reqs]
        if t + 1e-9 >= self.due["evaporate"]:
            self.due["evaporate"] += self.periods[self.pheromone.evaporate]
            self.pheromone.evaporate()
        if t + 1e-9 >= self.due["status"]:
            self.due["status"] += self.periods[self._publish_status]
            self._publish_status()
        cmd.states_sent, cmd.chirps_sent, cmd.deposits_sent = self.sent
        return cmd

    def _decide(self, now: float):
        """One control period at sim time `now`, inputs taken: the controller's Action (None before the
        first odometry), with the deposits, chirps and RobotState it makes published."""
        self.last_tick = now
        if self.odom is None:
            return None
        drop_stale(self.neighbours, now, 4 * self.behaviour.neighbour_ttl)
        chirps, self.chirps = self.chirps, []
        action, failed = self.guarded.step(convert.perception(now, self.odom, self.scan, self.light, self.on_target,
                                                              self.cliff, dict(self.neighbours), chirps))
        log = self.get_logger()
        if failed:  # one line; the robot stands still from now on, the launcher reports it (swarm.py)
            log.error(failed)
            self.robot.links.take()
        self.last_action = action
        for reason in self.robot.rejected:
            self.hood.reject(reason)  # inputs the plug-in refused (implausible chirps) count with the node's own
        self.robot.rejected.clear()
        x, y = convert.odom_xy(self.odom)
        stamp = self._stamp()
        for path, deposit in self.robot.pheromone.take():
            self._send(2, convert.deposit_msg(self.robot_id, x, y, deposit, path, stamp))
            log.info(f"deposited pheromone on a {len(path) - 1}-hop trail"
                     + (" to the target" if self.controller is not None else ""))
        for c in action.chirps:
            self._send(1, convert.chirp_msg(self.robot_id, x, y, c, stamp))
        if (self.state_in_tick or self.lockstep) and now + 1e-9 >= self.state_due:
            # the next due time advances by whole periods from the last (no drift, no burst after a stall)
            self.state_due = max(self.state_due + self.state_period, now + self.state_period - self.control_period / 2)
            self._publish_state()
        return action
