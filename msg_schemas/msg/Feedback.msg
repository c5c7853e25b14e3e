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
# Where the teacher's screen was at the press: the moves drawn after the credited one, up to the press.
# 0 (the default, and every oracle, which judges the Action itself): the credited move was on screen.
# A person's late press is credited to an earlier move (mtaps_ros/credit.py), so this tells timing from
# inaccuracy: the move on screen is the Transition `moves_late` moves after the credited one.
uint32 moves_late
# An undo: this message takes back the teacher's earlier Feedback on the same (episode, step, state, action)
# by carrying the opposite value, so F (a sum of values) is exactly as before that Feedback.
bool retraction
# Authentication (docs/security.md): this teacher's number for its Feedback, increasing; 0 = unsigned.
uint64 sequence
# HMAC-SHA256 over the canonical encoding of the fields (docs/security.md); all zero = unsigned.
uint8[32] tag
