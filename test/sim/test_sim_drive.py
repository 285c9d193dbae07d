"""The drive law alone (no pybullet): acceleration limits, motor and friction caps, gravity hold, anti-windup."""
import math

import numpy as np
import pytest

from collabots_ros.sim.drive import GRAVITY, DriveLimits, drive
from collabots_ros.sim.physics import WorldParams

PR = WorldParams()
LIM = DriveLimits(time_step=PR.time_step, robot_mass=PR.robot_mass, robot_radius=PR.robot_radius,
                  max_accel=PR.max_accel, max_alpha=PR.max_alpha, traction_mu=PR.traction_mu,
                  max_drive_force=PR.max_drive_force, motor_tau=PR.motor_tau, inertia_z=1.6e-3, inertia_xy=9.5e-4)
WEIGHT = PR.robot_mass * GRAVITY


def pitched(theta: float) -> np.ndarray:
    """(1, 3, 3) body -> world for a body pitched nose-up by theta (on a slope rising along +x)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]])


def step(v_goal=0.0, w_goal=0.0, v_ref=0.0, w_ref=0.0, integ=None, rot=None, lin=(0, 0, 0), ang=(0, 0, 0),
         normal=WEIGHT):
    rot = np.eye(3)[None] if rot is None else rot
    reaction = normal * rot[:, :, 2]  # the ground pushes along the body's up axis
    return drive(LIM, np.array([v_goal]), np.array([w_goal]), np.array([v_ref]), np.array([w_ref]),
                 np.zeros((1, 3)) if integ is None else np.array([integ], dtype=float), rot,
                 np.array([lin], dtype=float), np.array([ang], dtype=float), reaction)


def test_reference_is_acceleration_limited_and_the_push_is_forward_within_both_caps():
    out = step(v_goal=0.2, w_goal=1.0)
    assert out.v_ref[0] == pytest.approx(PR.max_accel * PR.time_step)
    assert out.w_ref[0] == pytest.approx(PR.max_alpha * PR.time_step)
    fx, fy, fz = out.force[0]
    assert fx > 0 and fy == pytest.approx(0.0) and fz == pytest.approx(0.0)
    assert fx <= min(PR.max_drive_force, PR.traction_mu * WEIGHT) + 1e-12
    assert abs(out.torque[0, 2]) <= PR.traction_mu * WEIGHT * PR.robot_radius + 1e-12


def test_no_ground_contact_no_traction_and_the_integrators_reset():
    out = step(v_goal=0.2, v_ref=0.1, integ=(0.3, 0.1, 0.2), normal=0.0)
    assert out.grip[0] == 0.0
    assert np.all(out.force == 0.0) and np.all(out.torque == 0.0)
    assert np.all(out.integ == 0.0)


def test_friction_circle_caps_the_combined_force():
    out = step(lin=(0.0, 0.5, 0.0), normal=0.5)  # sliding sideways on a light contact
    assert np.hypot(*out.force[0, :2]) == pytest.approx(PR.traction_mu * 0.5)


def test_a_body_at_rest_on_a_slope_is_held_against_gravity_up_to_the_motor_cap():
    theta = math.radians(10.0)
    out = step(rot=pitched(theta), normal=WEIGHT * math.cos(theta))
    along = out.force[0] @ pitched(theta)[0][:, 0]
    assert along == pytest.approx(WEIGHT * math.sin(theta), rel=1e-6)  # holds m g sin(theta): no creep back
    steep = math.radians(25.0)  # asin(1.5 / 4.9) = 17.8 deg is the most the motors hold
    out = step(rot=pitched(steep), normal=WEIGHT * math.cos(steep))
    assert out.force[0] @ pitched(steep)[0][:, 0] == pytest.approx(PR.max_drive_force)


def test_saturated_axes_stop_integrating():
    out = step(v_goal=0.0, v_ref=0.0, lin=(-1.0, 0.0, 0.0), integ=(0.05, 0.0, 0.0))  # far behind: saturated
    assert out.force[0, 0] == pytest.approx(PR.max_drive_force)
    assert out.integ[0, 0] == pytest.approx(0.05)  # held, not wound up


def test_roll_and_pitch_rates_are_damped_yaw_rate_is_not():
    out = step(ang=(0.5, 0.0, 0.0))
    assert out.torque[0, 0] < 0  # against the roll
    out = step(ang=(0.0, 0.0, 0.5))
    assert out.torque[0, 0] == pytest.approx(0.0) and out.torque[0, 2] < 0  # the yaw loop brakes the spin
