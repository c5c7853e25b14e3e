"""A teacher's membership of a session, shared by the oracle and the human teacher: ARRIVE on the
transient_local events topic (late learners still get it), a liveliness heartbeat asserted while the process
runs (how the learner notices a kill -9 or a cut link), ARRIVE again when the learner declared it LOST while
it was still here (a link cut and restored, a stalled process), and exactly one LEAVE.

A process stopped longer than the lease (Ctrl-Z, SIGSTOP) is declared LOST, and once it runs again it hears that
LOST. If it hears nothing at all, it is deaf: on the learner's host, Fast DDS 2.14's shared-memory transport can
leave a resumed process without its input (the others' watchdog marks its port dead while it is stopped, and
the port is made anew while they still write to the old one). A deaf teacher would be admitted again by its
heartbeat and make every step wait for it; it says so and leaves instead (`deaf`)."""
import time

from rclpy.duration import Duration

from mtaps_interfaces.msg import TeacherEvent
from mtaps_ros.nodes import convert, qos
from mtaps_ros.nodes.runtime import BadInput

LEAVE_ACK_TIMEOUT_S = 2.0
# A stall this long is past the lease and the learner's grace: the learner has published a LOST of this teacher.
STALL_S = qos.LIVELINESS_LEASE_S + 1.0
# A resumed process that heard nothing from the session this long after a stall is deaf (its LOST, a reliable
# transient_local event, comes within a heartbeat period of a hearing process's resumption).
HEAR_S = 5.0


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
        self.clock = time.monotonic
        self.ticked_at = self.clock()
        self.resumed_at = None      # the end of a stall not yet followed by a message from the session
        self.deaf = False
        self.on_deaf = lambda: None   # the owner's way out: a teacher leaves (LEAVE on close) and exits 1
        qos.subscription(node, TeacherEvent, "teacher_events", self.on_teacher_event)
        node.create_timer(qos.LIVELINESS_ASSERT_PERIOD_S, self.watch_stall)

    def heard(self):
        """A message from the session came: the teacher hears (its nodes call this from their callbacks)."""
        self.resumed_at = None

    def watch_stall(self):
        """Notice a stall (this timer did not run for STALL_S), then deafness: nothing heard HEAR_S after it."""
        now = self.clock()
        if self.arrived and not self.left and now - self.ticked_at >= STALL_S:
            self.resumed_at = now
        elif self.resumed_at is not None and now - self.resumed_at >= HEAR_S and not self.deaf:
            self.deaf = True
            self.node.get_logger().error(
                f"deaf after a stall: nothing from the session in {HEAR_S:.0f} s since this process ran again "
                "(a process stopped on the learner's host can lose its shared-memory input): leaving; start "
                "this teacher again to teach on")
            self.on_deaf()
        self.ticked_at = now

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
        self.heard()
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
