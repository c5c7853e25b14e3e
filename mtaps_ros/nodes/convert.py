"""Messages to and from core values: the only place that knows both the .msg fields and the core's dicts."""
from array import array

import numpy as np

from mtaps_interfaces.msg import LearnerStatus, TeacherEvent, TeacherTables


def doubles(table):
    """A float64[] field's value from a flat array: its bytes as they are, the same doubles. From a list it cost
    about 1.5 ms per 10,000 numbers and a Python float each (Learner.status(table=doubles))."""
    packed = array("d")
    packed.frombytes(np.ascontiguousarray(table, dtype=np.float64).tobytes())
    return packed


def status_message(status, stamp, extra_rejected=None):
    """LearnerStatus from core Learner.status(); `extra_rejected` adds the node's own refusals
    (e.g. a Transition for a step the learner did not take) to the core's counters."""
    extra = extra_rejected or {}
    msg = LearnerStatus(
        episode=status["episode"], num_states=status["num_states"], num_actions=status["num_actions"],
        global_q=status["global_q"], global_f=status["global_f"],
        teachers=[TeacherTables(teacher_id=t["teacher_id"], q=t["q"], f=t["f"], feedback_count=t["feedback_count"])
                  for t in status["teachers"]],
        merged_teacher_ids=status["merged_teacher_ids"], merged_weights=status["merged_weights"],
        rejected_feedback=status["rejected_feedback"] + extra.get("feedback", 0),
        rejected_transitions=status["rejected_transitions"] + extra.get("transitions", 0),
        rejected_events=status["rejected_events"] + extra.get("events", 0))
    msg.header.stamp = stamp
    return msg


def teacher_event(teacher_id, kind, episode, stamp, leave_episode=0, description=""):
    msg = TeacherEvent(teacher_id=teacher_id, kind=kind, episode=episode, leave_episode=leave_episode,
                       description=description)
    msg.header.stamp = stamp
    return msg


def stamp_seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def message_dict(msg, fields):
    """The `fields` of a message as plain values (arrays as lists), for logs and JSON."""
    return {name: (list(getattr(msg, name)) if isinstance(getattr(msg, name), (list, tuple)) or
                   hasattr(getattr(msg, name), "tolist") else getattr(msg, name)) for name in fields}


def status_dict(msg):
    """A LearnerStatus as the plain dict status_message() was made from."""
    row = message_dict(msg, ("episode", "num_states", "num_actions", "global_q", "global_f",
                             "merged_teacher_ids", "merged_weights", "rejected_feedback",
                             "rejected_transitions", "rejected_events"))
    row["teachers"] = [{"teacher_id": t.teacher_id, "q": list(t.q), "f": list(t.f),
                        "feedback_count": t.feedback_count} for t in msg.teachers]
    return row
