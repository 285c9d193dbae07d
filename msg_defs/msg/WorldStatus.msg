# The world node's progress, published on /world/status.

Header header                     # stamp: sim time
float64 sim_time                  # [s]
float64 wall_time                 # [s] since the world started stepping
float64 real_time_factor          # achieved sim/wall over the last report period
float64 target_real_time_factor   # the real_time_factor parameter (0 = as fast as possible)
uint32 robots_spawned
uint32 robots_active              # robots with commands newer than cmd_timeout
uint32[<=4096] links_a            # physical links between robots (pairs links_a[k] - links_b[k])
uint32[<=4096] links_b
