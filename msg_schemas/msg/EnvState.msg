# The env's current step and phase, on /mtaps/env/state (reliable, transient_local, depth 1): republished
# whenever it changes, so a node that joins late learns where the session is, and everybody learns its end.
uint8 RUNNING=0
# Paced mode only: no move is applied until the session is resumed.
uint8 PAUSED=1
# The session is over: no more steps. Teachers send LEAVE and exit; the learner merges, saves and exits.
uint8 FINISHED=2
std_msgs/Header header
uint8 phase
# The step the env waits to apply next (after FINISHED: the last one applied).
uint32 episode
uint32 step
uint32 state
# The session's length in episodes: the first episode that never starts, which a teacher present to the
# end names in its LEAVE.
uint32 episodes
# Reward of the current episode so far: the same for every viewer.
float64 episode_reward
# Paced mode: seconds each move stays before the next one is applied (0: lockstep).
float64 step_period
