# The learner's tables, once per episode and on every teacher event.
std_msgs/Header header
uint32 episode
# Shape of every table below: num_states x num_actions, flattened row-major.
uint32 num_states
uint32 num_actions
float64[] global_q
float64[] global_f
# Present teachers in order of arrival; the last one's Q is the one the learner acts with.
TeacherTables[] teachers
# w_n of every teacher merged so far, in merge order.
string[] merged_teacher_ids
float64[] merged_weights
# Input refused because it was malformed or out of range.
uint32 rejected_feedback
uint32 rejected_transitions
uint32 rejected_events
