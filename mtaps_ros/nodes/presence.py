"""A teacher's membership of a session, shared by the oracle and the human teacher: ARRIVE on the
transient_local events topic (late learners still get it), a liveliness heartbeat the middleware keeps
asserting while the process lives (how the learner notices a kill -9), and exactly one LEAVE."""
from rclpy.duration import Duration
from std_msgs.msg import Empty

from mtaps_interfaces.msg import TeacherEvent
from mtaps_ros.nodes import convert, qos

LEAVE_ACK_TIMEOUT_S = 2.0


class Presence:
    def __init__(self, node, teacher_id):
        self.node, self.teacher_id = node, teacher_id
        self.events = qos.publisher(node, TeacherEvent, "teacher_events")
        self.heartbeat = node.create_publisher(Empty, qos.alive_topic(teacher_id), qos.ALIVE)
        self.arrived = self.left = False
        self.signer = None            # an admission.MessageSigner: ARRIVE and LEAVE signed with the teacher's key

    def arrive(self, episode, leave_episode, description):
        """ARRIVE at `episode`; `leave_episode` > episode announces the departure in advance (else 0)."""
        leave = leave_episode if leave_episode > episode else 0
        self.events.publish(self.signed(convert.teacher_event(self.teacher_id, TeacherEvent.ARRIVE, episode,
                                                              self.stamp(), leave_episode=leave,
                                                              description=description)))
        self.arrived = True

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
