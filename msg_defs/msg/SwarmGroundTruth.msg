# Ground truth of every robot body, published by the world node on /world/ground_truth for the
# measurement component (loop functions) only. Robot nodes never subscribe to it.

std_msgs/Header header            # stamp: sim time
uint32[] robot_ids
float64[] x                       # [m], world frame
float64[] y
float64[] yaw                     # [rad]
float64[] vx                      # [m/s], world frame
float64[] vy
