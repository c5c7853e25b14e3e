# The study log: one key a person pressed at the human teacher, what was on screen, and what it became.
# On /mtaps/teachers/<id>/keys (reliable, transient_local, depth 1000), so the bag holds every key.
uint8 FEEDBACK=0
uint8 UNDO=1
uint8 IGNORED=2
uint8 LEAVE=3
# 'r': the person said READY (PaceControl) to a session waiting for its people to be ready.
uint8 READY=4
# When the key was read.
std_msgs/Header header
string teacher_id
# The key as typed; a control character is drawn as '?' and keeps its code in `code`.
string key
uint32 code
uint8 outcome
# IGNORED: why (e.g. "not a key", "nothing to undo", "no move on screen yet", "not connected yet").
string reason
# The move on screen at the press (`shown` false: none yet), and how long it had been on screen.
bool shown
uint32 shown_episode
uint32 shown_step
uint32 shown_state
uint8 shown_action
float64 shown_for
# FEEDBACK and UNDO: the Feedback sent (the move it is credited to, value, moves_late as in Feedback.msg).
int8 value
uint32 episode
uint32 step
uint32 state
uint8 action
uint32 moves_late
