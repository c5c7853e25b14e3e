"""Feedback intake that a flood cannot starve: messages are taken raw, every message already queued is drained
in one executor wake-up (a wake-up costs many times a take), and a message from a teacher id the node does not
wait for is dropped after reading only its teacher_id from the CDR bytes, never deserialized. A flood from
rogue ids then costs a few microseconds a message, and the genuine feedback behind it is not pushed out of
the queue by messages nobody will use. The queue is deep (QUEUE_DEPTH) for the same reason: a node that
is not scheduled for a while under load still finds the genuine messages there.

A node that needs the Feedback only at known moments (the lockstep learner, when the step's Transition comes;
the lockstep env, once it has an Action to apply) gives `wakes_when`: while it is false the executor does not
wait on the subscription, so neither a teacher's answer nor a flood wakes the node, and the owner takes what
queued with drain() at that moment. An executor wake-up costs more than a take (bench/wakeups.py)."""
import copy
import struct

from rclpy.serialization import deserialize_message

from mtaps_ros.nodes import qos
from mtaps_interfaces.msg import Feedback

# About 4 s of a flood at full rate from one Python process; a subscription's depth is not part of QoS matching.
QUEUE_DEPTH = 10_000


def cdr_teacher_id(raw):
    """Feedback.teacher_id read from its CDR bytes (after the header's stamp and frame_id), or None."""
    try:
        order = "<" if raw[1] == 1 else ">"
        frame_length = struct.unpack_from(order + "I", raw, 4 + 8)[0]
        at = (8 + 4 + frame_length + 3) & ~3
        length = struct.unpack_from(order + "I", raw, 4 + at)[0]
        if length == 0 or 4 + at + 4 + length > len(raw):
            return None
        return raw[4 + at + 4:4 + at + 4 + length - 1].decode()
    except (IndexError, struct.error, UnicodeDecodeError):
        return None


def take_all(subscription, raw=False, with_info=False):
    """Every message already queued on `subscription`, taken past the executor (one wake-up for a burst), or
    (message, info) pairs `with_info`: rclpy's private Subscription.handle.take_message, used only here
    (test/test_intake.py checks it)."""
    handle = subscription.handle
    with handle:            # holds the handle alive while taking; its __enter__ returns nothing
        while (taken := handle.take_message(subscription.msg_type, raw)) is not None:
            yield taken if with_info else taken[0]


class FeedbackIntake:
    """Calls `handle(msg)` with each Feedback whose teacher id passes `wanted(id)`, in arrival order; the rest
    go to `unwanted(teacher_id)` undecoded. With `wakes_when`, a message wakes the node only while
    `wakes_when()` holds; otherwise it waits for the owner's drain()."""

    def __init__(self, node, wanted, handle, unwanted, wakes_when=None):
        self.wanted, self.handle, self.unwanted = wanted, handle, unwanted
        topic, profile = qos.TOPICS["feedback"]
        deep = copy.copy(profile)
        deep.depth = QUEUE_DEPTH
        group = qos.WakesWhen(wakes_when) if wakes_when else None
        self.subscription = node.create_subscription(Feedback, topic, self.on_raw, deep, raw=True,
                                                     event_callbacks=qos.QUIET_SUBSCRIPTION, callback_group=group)

    def on_raw(self, raw):
        self.take(raw)
        self.drain()

    def drain(self):
        """Handle every message already queued. The learner calls it before it applies a LEAVE or a LOST: the
        executor serves the events subscription before this one, so without it a teacher's last feedback,
        delivered before its LEAVE, could be handled after the merge and lost."""
        for raw in take_all(self.subscription, raw=True):
            self.take(raw)

    def take(self, raw):
        teacher_id = cdr_teacher_id(raw)
        if teacher_id is None or not self.wanted(teacher_id):
            self.unwanted(teacher_id)
            return
        try:
            msg = deserialize_message(raw, Feedback)
        except RuntimeError:        # rmw's RMWError: bytes that are no Feedback (cut, or one of an older schema)
            self.unwanted(teacher_id)
            return
        self.handle(msg)
