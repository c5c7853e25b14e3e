# A teacher joins or leaves the session.
uint8 ARRIVE=0
uint8 LEAVE=1
# Published by the learner when a teacher's liveliness lapsed without a LEAVE.
uint8 LOST=2
std_msgs/Header header
string teacher_id
uint8 kind
# The first episode the event applies to: a learner applies it before it starts that episode,
# or at once when that episode has already begun.
uint32 episode
# ARRIVE only: the first episode without this teacher, known in advance (0: until it sends LEAVE).
uint32 leave_episode
# What the teacher is: the YAML of an oracle's model, or "human".
string description
# Authentication (docs/security.md): this teacher's number for its TeacherEvents, increasing; 0 = unsigned
# (the learner's LOST and re-admission ARRIVE are unsigned: it is not the teacher).
uint64 sequence
# HMAC-SHA256 over the canonical encoding of the fields (docs/security.md); all zero = unsigned.
uint8[32] tag
