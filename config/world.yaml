# Defaults of every world node parameter (README, 'Parameters'); written by tools/sync_params.py from the declarations.
/**:
  ros__parameters:
    scenario: 'default'
    robot_count: 0
    gui: false
    real_time_factor: 1.0
    duration: 0.0
    seed: 0
    tick_rate: 50.0
    odom_rate: 10.0
    proximity_rate: 10.0
    light_rate: 5.0
    ground_rate: 5.0
    ground_truth_rate: 5.0
    status_rate: 1.0
    wait_for_robots: 0.0
    time_step: 0.008333333333333333
    robot_radius: 0.08
    robot_height: 0.06
    robot_mass: 0.5
    max_speed: 0.25
    max_omega: 2.0
    max_accel: 0.5
    max_alpha: 4.0
    odom_noise: 0.01
    light_noise: 0.01
    proximity_rays: 8
    proximity_range: 0.5
    proximity_noise: 0.005
    cmd_timeout: 0.5
    attach_tolerance: 0.03
    traction_mu: 0.8
    max_drive_force: 1.5
    motor_tau: 0.05
    link_max_force: 200.0
    solver_iterations: 20
    solver_iterations_unlinked: 10
