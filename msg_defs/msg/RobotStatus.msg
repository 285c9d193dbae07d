# A robot node's communication counters, published on <ns>/status.

Header header
uint32 robot_id
uint64 delivered                  # swarm messages accepted (in range, valid)
uint64 out_of_range               # dropped by the exact distance check after the DDS content filter
uint64 rejected                   # invalid: NaN/inf, absurd values, unknown ids, own echoes excluded
uint64 filter_updates             # times the content filter box was re-set
uint32 neighbours                 # distinct senders heard within comm_range in the last second
uint32[<=1024] heard              # ids of all senders ever heard within comm_range
