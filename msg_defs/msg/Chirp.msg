# A "come hither" (or target-found / assemble) call, published on /swarm/chirp and relayed hop by hop.

uint8 COME_HITHER=0
uint8 TARGET_FOUND=1
uint8 ASSEMBLE=2
uint8 ASSEMBLE_HINGED=3               # a call for a hinged chain: a ramp, not a gap

Header header
uint32 sender_id                  # the robot that sent this copy (the relay)
float64 x                         # sender position [m], world frame (content-filter field)
float64 y
uint32 origin_id                  # the robot that first chirped
uint32 seq                        # origin's sequence number; (origin_id, seq) identifies a call
uint8 kind
geometry_msgs/Point target        # target area centre or assembly meeting point, world frame
float64 target_radius             # [m]; 0 if not a disc
float64 strength                  # 1.0 at the origin, decays per relay hop
uint8 hops                        # relay hops so far (0 at the origin)

# authentication (collabots_ros/swarm_key.py): HMAC-SHA256 over the fields above with the swarm key; empty without one
uint8[<=32] mac
