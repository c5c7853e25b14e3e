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
# The session's nonce for teacher message tags (docs/security.md): 16 random bytes per session (tags cover
# their 32 hex digits). Fixed-size, so the CDR stays a multiple of 4 bytes and DDS delivers it unpadded.
uint8[16] session_nonce
