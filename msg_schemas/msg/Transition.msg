# One environment step: env_node applied `action` in `state` and reached `next_state`.
std_msgs/Header header
uint32 episode
uint32 step
uint32 state
uint8 action
float64 reward
uint32 next_state
# The episode ended in a goal or a hole (no bootstrapping from next_state).
bool done
# The episode hit max_moves without ending (next_state is bootstrapped).
bool truncated
# Teachers whose Feedback (or ABSTAIN) on this step the env collected before stepping.
# A lockstep learner waits for exactly these before it acts again.
string[] feedback_from
