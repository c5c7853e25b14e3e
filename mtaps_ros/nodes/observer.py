"""The session observer of `mtaps session` (and of the tests): an rclpy node that fills a SessionLog from the
session's topics. It shares the CPU with the nodes it watches, so it must cost them little: feedback from ids
that never ARRIVEd is counted unread (nodes/intake.py), and `drain` takes every queued message of every topic
in one go, so a burst costs one executor wake-up rather than one per message."""
from rclpy.node import Node

from mtaps_interfaces.msg import LearnerStatus, TeacherEvent, Transition
from mtaps_ros.nodes import qos
from mtaps_ros.nodes.convert import message_dict, stamp_seconds, status_dict
from mtaps_ros.nodes.intake import FeedbackIntake, take_all
from mtaps_ros.protocol import ARRIVE, EVENT_CODES, EVENT_NAMES, LOST

TRANSITION_FIELDS = ("episode", "step", "state", "action", "reward", "next_state", "done", "truncated",
                     "feedback_from")
FEEDBACK_FIELDS = ("teacher_id", "episode", "step", "state", "action", "value", "retraction")


class SessionObserver(Node):
    """`admit(kind, msg)` is the session's gate for teacher messages (mtaps_ros/session_auth.py): what the
    learner refuses is not credited to anybody in the summary either."""

    def __init__(self, log, context=None, admit=lambda kind, msg: True):
        super().__init__("mtaps_session", context=context, start_parameter_services=False)  # fewer to wake
        self.log, self.admit = log, admit
        self.handlers = [qos.subscription(self, Transition, "transition", self.on_transition),
                         qos.subscription(self, TeacherEvent, "teacher_events", self.on_event),
                         qos.subscription(self, LearnerStatus, "status", self.on_status)]
        self.feedback = FeedbackIntake(self, log.keeps_feedback_of, self.on_feedback, log.ignore_feedback)

    def on_transition(self, msg):
        self.log.add_transition(message_dict(msg, TRANSITION_FIELDS), stamp_seconds(msg.header.stamp))

    def on_feedback(self, msg):
        if self.admit("feedback", msg):
            self.log.feedback.append(message_dict(msg, FEEDBACK_FIELDS))

    def on_event(self, msg):
        if msg.kind != EVENT_CODES[LOST] and not self.admit("teacher_event", msg):
            return              # LOST is the learner's, never a teacher's
        if msg.kind == EVENT_CODES[ARRIVE]:
            self.log.teachers.add(msg.teacher_id)
        row = message_dict(msg, ("teacher_id", "episode", "leave_episode", "description"))
        self.log.events.append(dict(row, kind=EVENT_NAMES.get(msg.kind, str(msg.kind)),
                                    stamp=stamp_seconds(msg.header.stamp)))

    def on_status(self, msg):
        self.log.add_status(status_dict(msg), stamp_seconds(msg.header.stamp))

    def drain(self):
        """Handle every message already queued, events first (an ARRIVE lets its teacher's feedback in)."""
        for subscription in (self.handlers[1], self.handlers[0], self.handlers[2]):
            for msg in take_all(subscription):
                subscription.callback(msg)
        self.feedback.drain()
