"""Steering, shared by every layer: the Wish a layer proposes, angle wrapping, the turn-rate clamp, the unicycle
command that follows a world-frame velocity or a heading, and the ring's radius."""

from __future__ import annotations

import math
from dataclasses import dataclass

from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.params import BehaviourParams

TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@dataclass
class Wish:
    """A unicycle command a layer would like: forward speed (m/s) and turn rate (rad/s)."""

    v: float
    omega: float



def ring_radius(target: TargetEstimate, params: BehaviourParams) -> float:
    """R = target_radius + robot_radius + ring_margin unless perimeter_radius is given."""
    if params.perimeter_radius is not None:
        return params.perimeter_radius
    return target.radius + params.robot_radius + params.ring_margin


def clamp(value: float, limit: float) -> float:
    """value limited to [-limit, limit]: the one turn-rate (and speed) clamp of controller and bodies."""
    return max(-limit, min(limit, value))


def steer(vx: float, vy: float, yaw: float, params: BehaviourParams, reverse: bool = True) -> Wish:
    """Unicycle command following a world-frame velocity wish (v = |u| cos(e), omega = k e)."""
    speed = math.hypot(vx, vy)
    if speed < 1e-9:
        return Wish(0.0, 0.0)
    err = wrap(math.atan2(vy, vx) - yaw)
    sign = 1.0
    if reverse and abs(err) > 0.5 * math.pi:  # backing up is cheaper than turning round
        err = wrap(err + math.pi)
        sign = -1.0
    v = sign * min(speed, params.max_speed) * max(math.cos(err), 0.0)
    return Wish(v, clamp(params.k_heading * err, params.max_omega))


MIN_TURN_RATE = 0.6  # rad/s; one 10 Hz tick turns 0.06 rad, inside the 0.1 rad alignment band


def steer_heading(
    heading: float, speed: float, yaw: float, params: BehaviourParams, align: float = math.pi
) -> Wish:
    """Drive forward along a heading; turn in place while the heading error exceeds ``align``."""
    if abs(wrap(heading - yaw)) > align:
        err = wrap(heading - yaw)
        # a floor on the turn rate: a body on rough ground does not turn at k e = 0.2 rad/s, and a
        # finder that never aligns within `align` never starts its leg (seen over the runtime)
        omega = math.copysign(max(abs(params.k_heading * err), MIN_TURN_RATE), err)
        return Wish(0.0, clamp(omega, params.max_omega))
    return steer(speed * math.cos(heading), speed * math.sin(heading), yaw, params, reverse=False)
