# Lockstep (docs/lockstep.md): the world's start of control period `period`, on /world/step.
# Every live robot answers with a StepCommand for this period before the world steps on. The counts say
# what each robot published on the swarm topics in the periods before this one, so that a receiver knows
# when it holds all of them.

Header header                     # stamp: sim time at the start of the period
uint32 period                     # k; sim time = k * period length (announce: the start-up generation)
bool announce                     # true while the world waits for its robots: not a period yet
bool stop                         # the run ends here: no StepCommand is expected
bool observe                      # the observers (the measurement) answer this period too: ground truth was published
uint32 robot_processes            # announce: distinct robot processes heard (their publishers' matches)
uint32 listeners                  # announce: other processes every robot's swarm writers must match (a recorder)
uint32[<=4096] robot_ids          # the live robots of this period, ascending
uint32[<=4096] counted_ids        # every robot that has taken part (the live ones and those that left)
uint32[<=4096] states_sent        # per counted_ids[k]: RobotStates published in periods before this one
uint32[<=4096] chirps_sent        # Chirps, the same way
uint32[<=4096] deposits_sent      # PheromoneDeposits, the same way
uint32[<=4096] hello_ids          # announce: the robots whose HELLO the world holds (they say it no more)
uint32[<=4096] ready_ids          # announce: the robots (and observer) whose READY the world holds
uint8[<=32] mac                   # with the swarm key: HMAC-SHA256 over the fields (docs/security.md); else empty
