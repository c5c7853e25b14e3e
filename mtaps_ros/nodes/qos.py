"""rclpy QoS profiles of the /mtaps topics, built from the one table in mtaps_ros/topics.py, and the
liveliness leases by which the learner notices a dead teacher or a dead env (their alive topics)."""
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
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


# The data topics' endpoints go without rclpy's default event handlers (a warning on an incompatible QoS or
# type): each is a waitable that every executor wake-up adds to its wait set, two per endpoint, and they cost
# a node more than its own callbacks (bench/wakeups.py). Our endpoints take their QoS from the one
# table, so they cannot disagree among themselves; a foreign endpoint that does still warns on its side.
# learner_node's heartbeat watches go without them too (with 20 teachers they were 40 waitables): a teacher
# whose heartbeat offers no lease is never heard, and the learner declares it LOST after 3 s, saying so.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)


def publisher(node, msg_type, name):
    topic, profile = TOPICS[name]
    return node.create_publisher(msg_type, topic, profile, event_callbacks=QUIET_PUBLISHER)


def subscription(node, msg_type, name, callback, **kwargs):
    topic, profile = TOPICS[name]
    kwargs.setdefault("event_callbacks", QUIET_SUBSCRIPTION)
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
