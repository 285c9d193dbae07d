# Lockstep (docs/lockstep.md): the COMMAND answers of one robot process's nodes to the world's Step, in one
# sample on /world/step_commands. Entry k is robot_ids[k]'s StepCommand (phase COMMAND) for `period`: one
# sample a process instead of one a node (at 200 robots the world took 2,000 a second). HELLO, READY and
# LEAVE, and the observer's answers, stay StepCommands.

uint32 period                     # the Step answered
uint64 process_id                 # the process that sent it (as in its nodes' HELLO)
uint32[<=4096] robot_ids          # ascending
float64[<=4096] v                 # m/s, forward, per robot
float64[<=4096] omega             # rad/s
uint32[<=4096] states_sent        # running totals through this period (RobotState, Chirp, PheromoneDeposit)
uint32[<=4096] chirps_sent
uint32[<=4096] deposits_sent
# layer 5's link requests, flattened: robot_ids[k] has link_count[k] of them (at most 16), after those of the
# robots before it
uint8[<=4096] link_count
uint32[<=65536] link_other
bool[<=65536] link_attach
bool[<=65536] link_hinge
uint8[<=32] mac                   # with the swarm key: HMAC-SHA256 over the fields (docs/security.md); else empty
