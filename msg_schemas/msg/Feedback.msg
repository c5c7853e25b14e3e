# A teacher's binary judgement of the (state, action) it saw at (episode, step).
int8 POSITIVE=1
int8 NEGATIVE=-1
# The teacher saw the step and chose not to judge it. Lockstep envs use it to move on; learners do not learn from it.
int8 ABSTAIN=0
std_msgs/Header header
string teacher_id
uint32 episode
uint32 step
uint32 state
uint8 action
int8 value
