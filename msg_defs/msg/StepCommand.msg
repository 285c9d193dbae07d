# Lockstep (docs/lockstep.md): a robot's answer to the world's Step, on /world/step_command.
# A robot node's drive command for the period and the running totals of its swarm messages; the
# measurement (an observer) answers the same way with OBSERVER as its id.

uint32 OBSERVER=4294967295

uint32 robot_id
uint32 period                     # the Step answered (READY: the announce generation it was checked for)
uint8 phase                       # HELLO, READY (before the first period), COMMAND, or LEAVE
uint8 HELLO=0
uint8 READY=1
uint8 COMMAND=2
uint8 LEAVE=3                     # remove_ids (or robot_id) leave the run now: nobody waits for them
uint64 process_id                 # HELLO: which process the node lives in (nodes of one process share a reader)
float64 v                         # m/s, forward
float64 omega                     # rad/s
uint32 states_sent                # running totals through this period (RobotState, Chirp, PheromoneDeposit)
uint32 chirps_sent
uint32 deposits_sent
# layer 5's link requests of this period (the world applies them in robot id order; results in the next frame)
uint32[<=16] link_other
bool[<=16] link_attach
bool[<=16] link_hinge
# an observer's requests: robots that leave the run after this period, and the end of the run
uint32[<=4096] remove_ids
bool stop
uint8[<=32] mac                   # with the swarm key: HMAC-SHA256 over the fields (docs/security.md); else empty
