"""rclpy QoS profiles of the /mtaps topics, built from the one table in mtaps_ros/topics.py, and the
liveliness leases by which the learner notices a dead teacher or a dead env (their alive topics)."""
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from mtaps_ros import topics
from mtaps_ros.protocol import is_teacher_id  # noqa: F401  (the nodes' one import of QoS and ids)

# The middleware asserts an AUTOMATIC liveliness while the process lives, so a kill -9 shows up as a lapsed
# lease about 1 s later, with no message needed. A subscriber asking for no lease (the recorder) still matches.
LIVELINESS_LEASE_S = 1.0


def _profile(topic):
    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topic.depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


# A teacher's or the env's heartbeat topic (std_msgs/Empty, never published). Not on a data topic: a subscriber
# asking for a lease cannot match a publisher offering none (a player replaying a bag).
ALIVE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))

TOPICS = {key: (topic.name, _profile(topic)) for key, topic in topics.BY_KEY.items()}
PARAMETER_CHANGES = (topics.PARAMETER_CHANGES.name, _profile(topics.PARAMETER_CHANGES))
ENV_ALIVE = "/mtaps/env/alive"


def alive_topic(teacher_id):
    """The per-teacher topic whose liveliness tells the learner the teacher process still runs."""
    return f"/mtaps/teachers/{teacher_id}/alive"


def publisher(node, msg_type, name):
    topic, profile = TOPICS[name]
    return node.create_publisher(msg_type, topic, profile)


def subscription(node, msg_type, name, callback, **kwargs):
    topic, profile = TOPICS[name]
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
