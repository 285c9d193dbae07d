# Lockstep (docs/lockstep.md): one robot's sensors at the start of a period, on /robot_<id>/sensors.
# The same readings the free-running world publishes on odom, proximity, light, ground and cliff, in one
# sample per period, so that a robot knows it holds all of them.

uint8 ODOM=1
uint8 PROXIMITY=2
uint8 LIGHT=4
uint8 GROUND=8                    # ground and cliff

Header header                     # stamp: sim time at the start of the period
uint32 period
uint32 robot_id
uint8 fresh                       # which readings were taken this period (ODOM | ...); the others repeat the last
# odometry, world frame (with the world's odometry noise)
float64 x
float64 y
float64 yaw
float64 vx
float64 vy
float64 omega
# proximity rays from the body centre (as LaserScan)
float32[<=256] ranges
float64 angle_min
float64 angle_increment
float64 range_min
float64 range_max
float64 light                     # illuminance reading
bool ground                       # on the target area
float64 cliff                     # m of drop ahead (Range.range)
float64 cliff_max                 # Range.max_range
# answers to the link requests of the previous period (layer 5)
uint32[<=16] link_other
bool[<=16] link_attach
bool[<=16] link_ok
string<=64 link_message           # the first refusal's reason, for the log
