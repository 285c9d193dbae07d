# std_msgs/Header with a bounded frame_id, so that every swarm message has a fixed maximum size and
# Fast DDS refuses an oversized sample before it is deserialised (docs/messages.md).

builtin_interfaces/Time stamp
string<=64 frame_id               # "world" or "robot_<id>/<link>"
