# A virtual pheromone deposit on the topological map, published on /swarm/pheromone.
# Receivers merge each deposit_id once; amounts are the sender's reinforcement strengths (agefactor^hops).

Header header
uint32 sender_id
float64 x                         # sender position [m], world frame (content-filter field)
float64 y
string<=32 deposit_id             # "<sender_id>:<seq>", unique per deposit, for de-duplication
uint32 seq
uint32[<=1024] path               # the places (topological-map node ids) of the reinforced path, in order
uint32[<=1024] edge_from          # reinforced links: edge_from[k] -> edge_to[k]
uint32[<=1024] edge_to
float64[<=1024] amounts           # reinforcement strength per link, 0 < amount <= 1
uint16 hops                       # path length in hops when deposited (aging exponent)
uint16 relay_hops                 # times this deposit has been relayed by neighbours

# authentication (collabots_ros/swarm_key.py): HMAC-SHA256 over the fields above with the swarm key; empty without one
uint8[<=32] mac
