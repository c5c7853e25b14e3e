"""The session protocol in one place, without rclpy: teacher-event kinds and their wire codes, how "never
leaves" is written on each side, step ids, the env's phases, teacher ids, and what each message means.

Layers: core imports nothing outside core, so the event vocabulary the learner schedules with is defined in
core/learner.py (ARRIVE, LEAVE, LOST, NEVER) and re-exported here; everything else (bags, nodes, the CLI)
imports it from this module. The wire codes equal the constants of msg_schemas/msg/*.msg (tested).

What each message means (topics and QoS: mtaps_ros/topics.py):
- EnvInfo: the map, sent once by env_node (transient_local).
- EnvState: where the env is, (episode, step, state) and its phase, republished on every change
  (transient_local, depth 1): a node that joins late, or restarts, learns the current step from it, and
  FINISHED tells every node that the session is over.
Steps are named by their id (episode, step), counted from 0 in every message; env and learner check every
message's id (and its state and action) against the step they are at.
- Action: the learner's choice for step (episode, step); the learner publishes it again when no reply came
  within its reply_timeout (a re-request: the env answers a repeated Action with the same Transition).
- Feedback: one teacher's judgement of the (state, action) of step (episode, step); at most one per
  teacher and step counts.
- Transition: env_node applied the Action of (episode, step); feedback_from lists the teachers whose
  Feedback on it the env collected before stepping.
- TeacherEvent: ARRIVE (with the announced leave episode, or NO_LEAVE), LEAVE, or LOST (published by the
  learner when a teacher's liveliness lapsed without LEAVE; ARRIVE again when it is heard again).
- LearnerStatus: the learner's tables, once per episode and on every teacher event that took effect."""
import re

from mtaps_ros.core.auth import TEACHER_ID
from mtaps_ros.core.learner import ARRIVE, LEAVE, LOST, NEVER

__all__ = ["ARRIVE", "LEAVE", "LOST", "NEVER", "EVENT_CODES", "EVENT_NAMES", "NO_LEAVE", "leave_to_wire",
           "leave_from_wire", "RUNNING", "PAUSED", "FINISHED", "PHASE_NAMES", "POSITIVE", "NEGATIVE", "ABSTAIN",
           "FEEDBACK_NAMES", "is_teacher_id", "clean_text"]

# TeacherEvent.kind on the wire (TeacherEvent.msg) <-> the core's event kinds.
EVENT_CODES = {ARRIVE: 0, LEAVE: 1, LOST: 2}
EVENT_NAMES = {code: kind.upper() for kind, code in EVENT_CODES.items()}

# "Never leaves": NEVER (-1) in configs, the core and the runner; TeacherEvent.leave_episode is unsigned, so an
# ARRIVE without an announced departure carries NO_LEAVE (0, never a valid leave episode: it is > the join).
NO_LEAVE = 0


def leave_to_wire(leave_episode, join_episode):
    """TeacherEvent.leave_episode for a core leave episode (NEVER or one not after the join: NO_LEAVE)."""
    return leave_episode if leave_episode > join_episode else NO_LEAVE


def leave_from_wire(leave_episode, join_episode):
    """The core leave episode of an ARRIVE's leave_episode field."""
    return leave_episode if leave_episode > join_episode else NEVER


# EnvState.phase (EnvState.msg)
RUNNING, PAUSED, FINISHED = 0, 1, 2
PHASE_NAMES = {RUNNING: "RUNNING", PAUSED: "PAUSED", FINISHED: "FINISHED"}

# Feedback.value (Feedback.msg)
POSITIVE, NEGATIVE, ABSTAIN = 1, -1, 0
FEEDBACK_NAMES = {POSITIVE: "positive", NEGATIVE: "negative", ABSTAIN: "abstain"}


# A teacher id is a ROS name token (TEACHER_ID, core/auth.py: it names a key file too): it names the
# teacher's node and its alive topic.
TEACHER_ID_MAX = 64


def is_teacher_id(text):
    return len(text) <= TEACHER_ID_MAX and bool(TEACHER_ID.fullmatch(text))


CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def clean_text(text, limit=TEACHER_ID_MAX):
    """Text that came in a message, safe for a terminal or a log: control characters shown as '?', and cut
    to `limit` characters (with the length it had)."""
    text = CONTROL.sub("?", str(text))
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"
