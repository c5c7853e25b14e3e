# The pace of a paced session, on /mtaps/env/control (reliable, volatile, depth 100). The experimenter
# pauses, resumes or starts it (`mtaps pace pause|resume|start`); a person at a human teacher says READY.
# env_node with `start: ready` stays PAUSED at the first step until START, or until every person teaching
# (ARRIVE description "human") said READY.
uint8 PAUSE=0
uint8 RESUME=1
uint8 START=2
uint8 READY=3
std_msgs/Header header
uint8 command
# Who sent it: the teacher id for READY; for the others whatever names the sender (the env logs it).
string sender
