"""rclpy QoS profiles of the /mtaps topics, built from the one table in mtaps_ros/topics.py, and the
teachers' liveliness heartbeat."""
import re

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from mtaps_ros import topics


def _profile(topic):
    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topic.depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


# A teacher's heartbeat: the middleware asserts it while the process lives, so a kill -9 shows up as a lapsed
# lease about 1 s later, with no LEAVE message needed.
LIVELINESS_LEASE_S = 1.0
ALIVE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))

TOPICS = {key: (topic.name, _profile(topic)) for key, topic in topics.BY_KEY.items()}
PARAMETER_CHANGES = (topics.PARAMETER_CHANGES.name, _profile(topics.PARAMETER_CHANGES))
# The teachers' view of the env's phase until env_state joins topics.BY_KEY with the env publishing it.
ENV_STATE = (topics.ENV_STATE.name, _profile(topics.ENV_STATE))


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
