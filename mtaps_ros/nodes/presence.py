"""A teacher's membership of a session, shared by the oracle and the human teacher: ARRIVE on the
transient_local events topic (late learners still get it), a liveliness heartbeat asserted while the process
runs (how the learner notices a kill -9 or a cut link), ARRIVE again when the learner declared it LOST while
it was still here (a link cut and restored, a stalled process), and exactly one LEAVE."""
from rclpy.duration import Duration

from mtaps_interfaces.msg import TeacherEvent
from mtaps_ros.nodes import convert, qos
from mtaps_ros.nodes.runtime import BadInput

LEAVE_ACK_TIMEOUT_S = 2.0


def already_teaching(teacher_id):
    return BadInput(f"teacher id {teacher_id!r} is already teaching in this session: choose another id")


class Presence:
    def __init__(self, node, teacher_id):
        self.node, self.teacher_id = node, teacher_id
        self.events = qos.publisher(node, TeacherEvent, "teacher_events")
        self.heartbeat = qos.heartbeat(node, qos.alive_topic(teacher_id))
        self.arrived = self.left = False
        self.signer = None            # an admission.MessageSigner: ARRIVE and LEAVE signed with the teacher's key
        self.arrival = None         # (leave_episode, description) of the ARRIVE, to arrive again the same way
        self.stamps = set()         # (sec, nanosec) of every ARRIVE of ours: an earlier one of our id is not ours
        self.lost_at_episode = None  # the episode of a LOST of this teacher not yet followed by an ARRIVE
        self.after_lost = None
        qos.subscription(node, TeacherEvent, "teacher_events", self.on_teacher_event)

    def arrive(self, episode, leave_episode, description):
        """ARRIVE at `episode`; `leave_episode` > episode announces the departure in advance (else 0)."""
        leave = leave_episode if leave_episode > episode else 0
        stamp = self.stamp()
        self.stamps.add((stamp.sec, stamp.nanosec))
        self.events.publish(self.signed(convert.teacher_event(self.teacher_id, TeacherEvent.ARRIVE, episode,
                                                              stamp, leave_episode=leave,
                                                              description=description)))
        self.arrived, self.arrival = True, (leave_episode, description)

    def on_teacher_event(self, msg):
        """The learner's LOST of this teacher while it is here: it was cut off (or stalled) longer than the
        liveliness lease, and the learner merged it. The learner admits a LOST teacher again when its heartbeat
        comes back, publishing an ARRIVE for it; if none came within a lease of the LOST, ARRIVE again (at the
        LOST's episode, unless the stay is over by then)."""
        if msg.teacher_id != self.teacher_id or not self.arrived or self.left:
            return
        if msg.kind == TeacherEvent.ARRIVE and self.is_earlier_other(msg.header.stamp):
            self.left = True                        # no LEAVE: it would take the other one's tables away
            raise already_teaching(self.teacher_id)
        if msg.kind == TeacherEvent.ARRIVE:
            self.lost_at_episode = None             # admitted again (by the learner, or by our own ARRIVE)
        elif msg.kind == TeacherEvent.LOST and self.lost_at_episode is None:
            self.lost_at_episode = msg.episode
            self.node.get_logger().warning(f"declared LOST by the learner at episode {msg.episode} while still "
                                           "here (a cut link or a stall)")
            self.after_lost = self.node.create_timer(qos.LIVELINESS_LEASE_S, self.arrive_again)

    def is_earlier_other(self, stamp):
        """An ARRIVE of our id stamped before our first is another process's: the check before our ARRIVE
        (the events' history, the heartbeat) can miss it while discovery of that process is under way."""
        when = (stamp.sec, stamp.nanosec)
        return when not in self.stamps and when < min(self.stamps)

    def arrive_again(self):
        self.node.destroy_timer(self.after_lost)
        episode, self.lost_at_episode = self.lost_at_episode, None
        leave_episode, description = self.arrival
        if episode is None or self.left or 0 <= leave_episode <= episode:
            return
        self.node.get_logger().warning(f"not admitted again within {qos.LIVELINESS_LEASE_S} s of the LOST: "
                                       "arriving again")
        self.arrive(episode, leave_episode, description)

    def leave(self, episode, delivered_first=()):
        """LEAVE once, and wait until the subscribers have it, so it is not lost when the process exits. The
        publishers in `delivered_first` (the teacher's feedback) are acknowledged first: a feedback still in
        flight when the LEAVE is merged would be lost."""
        if not self.arrived or self.left:
            return
        self.left = True
        for publisher in delivered_first:
            publisher.wait_for_all_acked(Duration(seconds=LEAVE_ACK_TIMEOUT_S))
        self.events.publish(self.signed(convert.teacher_event(self.teacher_id, TeacherEvent.LEAVE, episode,
                                                              self.stamp())))
        self.events.wait_for_all_acked(Duration(seconds=LEAVE_ACK_TIMEOUT_S))

    def signed(self, msg):
        return msg if self.signer is None else self.signer.sign("teacher_event", msg)

    def stamp(self):
        return self.node.get_clock().now().to_msg()
