# Ground truth of every robot body, published by the world node on /world/ground_truth for the
# measurement component (loop functions) only. Robot nodes never subscribe to it.

Header header                     # stamp: sim time
uint32[<=1024] robot_ids
float64[<=1024] x                 # [m], world frame
float64[<=1024] y
float64[<=1024] yaw               # [rad]
float64[<=1024] vx                # [m/s], world frame
float64[<=1024] vy
