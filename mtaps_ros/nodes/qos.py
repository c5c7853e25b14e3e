"""The QoS of every /mtaps topic (docs/DESIGN.md, Topics), in one place so that publishers, subscribers and
the recorder always match: a mismatch in durability or reliability silently drops messages."""
import re

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth, durability=DurabilityPolicy.VOLATILE):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


STEP = _reliable(100)                       # action, transition, feedback
EVENTS = _reliable(100, DurabilityPolicy.TRANSIENT_LOCAL)
STATUS = _reliable(10)
ENV_INFO = _reliable(1, DurabilityPolicy.TRANSIENT_LOCAL)

# A teacher's heartbeat: the middleware asserts it while the process lives, so a kill -9 shows up as a lapsed
# lease about 1 s later, with no LEAVE message needed.
LIVELINESS_LEASE_S = 1.0
ALIVE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))

TOPICS = {
    "action": ("/mtaps/action", STEP),
    "transition": ("/mtaps/transition", STEP),
    "feedback": ("/mtaps/feedback", STEP),
    "teacher_events": ("/mtaps/teacher_events", EVENTS),
    "status": ("/mtaps/learner/status", STATUS),
    "env_info": ("/mtaps/env/info", ENV_INFO),
}


# A teacher id is a ROS name token: it names the teacher's node and its alive topic.
TEACHER_ID = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def is_teacher_id(text):
    return bool(TEACHER_ID.fullmatch(text))


def alive_topic(teacher_id):
    """The per-teacher topic whose liveliness tells the learner the teacher process still runs."""
    return f"/mtaps/teachers/{teacher_id}/alive"


def publisher(node, msg_type, name):
    topic, profile = TOPICS[name]
    return node.create_publisher(msg_type, topic, profile)


def subscription(node, msg_type, name, callback, **kwargs):
    topic, profile = TOPICS[name]
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
