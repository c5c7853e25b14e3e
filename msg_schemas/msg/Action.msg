# The learner's choice for one step; teachers evaluate it, env_node applies it.
std_msgs/Header header
uint32 episode
uint32 step
uint32 state
uint8 action
# The teachers whose tables shaped this choice; a lockstep env waits for their feedback.
string[] present_teachers
