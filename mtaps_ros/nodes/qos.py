"""rclpy QoS profiles of the /mtaps topics, built from the one table in mtaps_ros/topics.py, and the
liveliness leases by which the learner notices a dead teacher or a dead env (their alive topics). The
reliable writers' repair period (Fast DDS heartbeat) is in the profile of mtaps_ros/nodes/__init__.py."""
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty

from mtaps_ros import topics
from mtaps_ros.protocol import is_teacher_id  # noqa: F401  (the nodes' one import of QoS and ids)

# Liveliness on a lossy link (issue 8 item 4; measured by bench/two_hosts.py, README "Teachers on other
# machines"). A heartbeat publisher offers MANUAL_BY_TOPIC liveliness and asserts it every
# LIVELINESS_ASSERT_PERIOD_S from the node's own timer (heartbeat()), so a lease lapses only when
# LIVELINESS_LEASE_S / LIVELINESS_ASSERT_PERIOD_S = 8 assertions in a row are lost (2 % loss: 0.02**8) or the
# process is stopped, killed or starved of CPU for the whole lease. Why not AUTOMATIC: rmw_fastrtps sets its
# announcement period to 2/3 of the lease, so one lost announcement lapses the lease (1 s lease, 2 % loss: a
# teacher falsely LOST in 5 of 11 demo runs), and under CPU load on one machine a 1 s lease lapsed for 0.1 s.
# Why 2 s and not longer: a cut link (or a kill -9) gives LOST within lease + the learner's 0.25 s grace (a
# cut: 2.09-2.30 s), and 2 s keeps LOST inside the session's 3 s LEAVE fallback for a dead teacher.
# Subscribers request AUTOMATIC with the same lease, which a MANUAL_BY_TOPIC offer satisfies (as does any
# client's AUTOMATIC offer of at most 2 s); one asking for no lease (the recorder) still matches.
LIVELINESS_LEASE_S = 2.0
LIVELINESS_ASSERT_PERIOD_S = 0.25


def _profile(topic):
    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topic.depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


def _alive_profile(kind):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, liveliness=kind,
                      liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))


# A teacher's or the env's heartbeat topic (std_msgs/Empty, never published). Not on a data topic: a subscriber
# asking for a lease cannot match a publisher offering none (a player replaying a bag). ALIVE is what the
# watchers request, ALIVE_OFFER what heartbeat() publishes with.
ALIVE = _alive_profile(LivelinessPolicy.AUTOMATIC)
ALIVE_OFFER = _alive_profile(LivelinessPolicy.MANUAL_BY_TOPIC)

TOPICS = {key: (topic.name, _profile(topic)) for key, topic in topics.BY_KEY.items()}
BESIDE = {key: (topic.name, _profile(topic)) for key, topic in topics.BESIDE.items()}   # markers, pace controls
PARAMETER_CHANGES = (topics.PARAMETER_CHANGES.name, _profile(topics.PARAMETER_CHANGES))
ENV_ALIVE = "/mtaps/env/alive"


def alive_topic(teacher_id):
    """The per-teacher topic whose liveliness tells the learner the teacher process still runs."""
    return f"/mtaps/teachers/{teacher_id}/alive"


def heartbeat(node, topic):
    """The publisher on an alive topic whose liveliness `node` asserts every LIVELINESS_ASSERT_PERIOD_S while
    its executor runs: what the watchers' lease follows."""
    alive = node.create_publisher(Empty, topic, ALIVE_OFFER)
    node.create_timer(LIVELINESS_ASSERT_PERIOD_S, alive.assert_liveliness)
    alive.assert_liveliness()
    return alive


def publisher(node, msg_type, name):
    topic, profile = TOPICS[name] if name in TOPICS else BESIDE[name]
    return node.create_publisher(msg_type, topic, profile)


def subscription(node, msg_type, name, callback, **kwargs):
    topic, profile = TOPICS[name] if name in TOPICS else BESIDE[name]
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
