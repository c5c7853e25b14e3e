# The grid world a session runs in; transient_local, so late joiners and bags get it.
std_msgs/Header header
string map_name
# The ASCII grid, rows joined by newlines (see config/maps/).
string map_text
uint32 rows
uint32 cols
uint32 num_actions
uint32 start_state
uint32 max_moves
float64 gamma
# True Q by value iteration with gamma: rows*cols x num_actions, row-major.
float64[] true_q
# The session's nonce for teacher message tags (docs/security.md): 32 random hex digits per session.
string session_nonce
