"""The robots' drive law as a pure numpy function: wheel commands -> force and torque on each body.

Each robot is one rigid body with zero contact friction; its "wheels" are a traction model that,
every physics step, applies a horizontal force along the body's own axes tracking an acceleration-
limited velocity reference. The force is capped by the motor (max_drive_force) and by friction
(traction_mu * N, N = the normal force the ground really exerts on the body this step), so a robot
over a gap (N = 0) has no traction, and one on a slope steeper than asin(max_drive_force / (m g))
slides back. World._drive reads the bodies' states from pybullet, calls `drive`, applies the result.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GRAVITY", "DriveLimits", "DriveOutput", "drive"]

GRAVITY = 9.81


@dataclass(frozen=True)
class DriveLimits:
    """The body and motor constants the law needs (WorldParams' fields of the same names)."""

    time_step: float  # s, one physics step
    robot_mass: float  # kg
    robot_radius: float  # m, wheels at +-radius
    max_accel: float  # m/s^2 of the speed reference
    max_alpha: float  # rad/s^2 of the turn-rate reference
    traction_mu: float  # friction coefficient wheel / ground
    max_drive_force: float  # N, both motors
    motor_tau: float  # s, time constant of the wheel speed loop
    inertia_z: float  # kg m^2 about the body's up axis
    inertia_xy: float  # kg m^2 about a horizontal axis


@dataclass
class DriveOutput:
    force: np.ndarray  # (k, 3) N, world frame, at the centre of mass
    torque: np.ndarray  # (k, 3) N m, world frame
    grip: np.ndarray  # (k,) N, mu N: 0 where the wheels touch nothing (then nothing is applied)
    v_ref: np.ndarray  # (k,) the new speed reference
    w_ref: np.ndarray  # (k,) the new turn-rate reference
    integ: np.ndarray  # (k, 3) the new PI integrators


def drive(lim: DriveLimits, v_goal: np.ndarray, w_goal: np.ndarray, v_ref: np.ndarray, w_ref: np.ndarray,
          integ: np.ndarray, rot: np.ndarray, lin: np.ndarray, ang: np.ndarray, reaction: np.ndarray) -> DriveOutput:
    """One physics step of the drive law for k bodies.

    v_goal, w_goal (k,): the commanded speed and turn rate; v_ref, w_ref (k,), integ (k, 3): the law's state
    from the last step; rot (k, 3, 3) body -> world; lin, ang (k, 3): world-frame velocities; reaction (k, 3):
    the static contacts' summed reaction force on each body last step.
    """
    dt, m, iz = lim.time_step, lim.robot_mass, lim.inertia_z
    # acceleration limits on the reference: |dv/dt| <= max_accel, |domega/dt| <= max_alpha
    dv = np.clip(v_goal - v_ref, -lim.max_accel * dt, lim.max_accel * dt)
    dw = np.clip(w_goal - w_ref, -lim.max_alpha * dt, lim.max_alpha * dt)
    v_ref, w_ref = v_ref + dv, w_ref + dw
    ex, ey, ez = rot[:, :, 0], rot[:, :, 1], rot[:, :, 2]
    u = np.einsum("ki,ki->k", lin, ex)  # forward speed
    s = np.einsum("ki,ki->k", lin, ey)  # sideways slip
    r = np.einsum("ki,ki->k", ang, ez)  # yaw rate about the body axis
    # N = the reaction along the body's up axis: walls push sideways, and the wheels of a robot
    # lying on its back touch nothing, so neither gives traction
    normal = np.maximum(np.einsum("ki,ki->k", reaction, ez), 0.0)
    grip = lim.traction_mu * normal  # friction limit |F| <= mu N
    # wheel speed loops are PI (Ti = 4 tau: critically damped), so slopes and bumps cause no creep:
    # F = m/tau (e + 1/Ti int e dt) + m g e_z, the last term holding the frictionless body against gravity
    err = np.stack([v_ref - u, -s, w_ref - r], axis=1)
    new_integ = integ + err * dt
    pi = (err + new_integ / (4.0 * lim.motor_tau)) / lim.motor_tau
    # feed-forward of the reference's own acceleration (m dv_ref/dt) keeps the PI from winding up on ramps
    f_long = m * pi[:, 0] + m * GRAVITY * ex[:, 2] + m * dv / dt
    f_lat = m * pi[:, 1] + m * GRAVITY * ey[:, 2]
    f_long_c = np.clip(f_long, -lim.max_drive_force, lim.max_drive_force)
    total = np.hypot(f_long_c, f_lat)
    scale = np.where(total > grip, grip / np.maximum(total, 1e-12), 1.0)  # friction circle
    f_long_c, f_lat_c = f_long_c * scale, f_lat * scale
    # wheels at +-radius: a differential force pair gives yaw torque <= grip * radius
    tq_cap = grip * lim.robot_radius
    tq = iz * (pi[:, 2] + dw / dt)
    torque = np.clip(tq, -tq_cap, tq_cap)
    # anti-windup: keep integrating only where the actuator is not saturated; airborne wheels reset
    sat = np.stack([f_long_c != f_long, f_lat_c != f_lat, torque != tq], axis=1)
    new_integ = np.where(sat, integ, new_integ)
    new_integ[grip <= 0.0] = 0.0
    force = f_long_c[:, None] * ex + f_lat_c[:, None] * ey
    # wheel friction also damps roll and pitch: a frictionless disc spinning on its face wobbles
    tilt_rate = ang - r[:, None] * ez
    damp = -(lim.inertia_xy / lim.motor_tau) * tilt_rate
    dn = np.linalg.norm(damp, axis=1)
    damp *= np.where(dn > tq_cap, tq_cap / np.maximum(dn, 1e-12), 1.0)[:, None]
    return DriveOutput(force=force, torque=torque[:, None] * ez + damp, grip=grip, v_ref=v_ref, w_ref=w_ref,
                       integ=new_integ)
