# One robot's state, published on /swarm/pose at state_rate.
# x and y duplicate pose.position as plain fields so that receivers can put a DDS content filter on them.

uint8 LAYER_AVOID=0
uint8 LAYER_WANDER=1
uint8 LAYER_GUIDED=2
uint8 LAYER_CONGREGATE=3
uint8 LAYER_PERIMETER=4
uint8 LAYER_ASSEMBLY=5

Header header                     # stamp: sim time of the odometry reading; frame_id: world
uint32 robot_id
float64 x                         # sender position [m], world frame (content-filter field)
float64 y
geometry_msgs/Pose pose           # odometry pose, world frame
geometry_msgs/Twist velocity      # linear.x/y: world-frame velocity [m/s]; angular.z: yaw rate [rad/s]
uint8 layer                       # active subsumption layer (LAYER_*)

# PSO particle: current fitness (light reading) and the personal best
float64 fitness
float64 best_x
float64 best_y
float64 best_fitness

# perimeter formation
bool on_target                    # ground sensor reads the target area
bool target_known                 # target_* below are valid
float64 target_x
float64 target_y
float64 target_radius
float64 perimeter_angle           # own angle on the ring around the target [rad]; NaN if not on the ring

# self-assembly
uint32[<=16] links                # ids of robots this robot is physically linked to
float64 heading_vote              # proposed collective heading [rad] (assembly consensus); NaN if none

# authentication (collabots_ros/swarm_key.py): HMAC-SHA256 over the fields above with the swarm key; empty without one
uint8[<=32] mac
