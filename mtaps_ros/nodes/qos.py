"""rclpy QoS profiles of the /mtaps topics, built from the one table in mtaps_ros/topics.py, and the
liveliness leases by which the learner notices a dead teacher or a dead env (their alive topics). The
reliable writers' repair period (Fast DDS heartbeat) is in the profile of mtaps_ros/nodes/__init__.py."""
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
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
    alive = node.create_publisher(Empty, topic, ALIVE_OFFER, event_callbacks=QUIET_PUBLISHER)
    node.create_timer(LIVELINESS_ASSERT_PERIOD_S, alive.assert_liveliness)
    alive.assert_liveliness()
    return alive


# The data topics' endpoints go without rclpy's default event handlers (a warning on an incompatible QoS or
# type): each is a waitable that every executor wake-up adds to its wait set, two per endpoint, and they cost
# a node more than its own callbacks (bench/wakeups.py). Our endpoints take their QoS from the one
# table, so they cannot disagree among themselves; a foreign endpoint that does still warns on its side.
# learner_node's heartbeat watches go without them too (with 20 teachers they were 40 waitables): a teacher
# whose heartbeat offers no lease is never heard, and the learner declares it LOST after 3 s, saying so.
# So do the heartbeat publishers and /mtaps/parameter_changes (runtime.LiveParameters), in every node.
# Kept on the teacher events: a hand-made teacher whose ARRIVE offers the wrong durability learns why from
# the learner's log ("offering incompatible QoS ... DURABILITY", docs/teacher-protocol.md).
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
LOUD = {"teacher_events"}


class WakesWhen(MutuallyExclusiveCallbackGroup):
    """A callback group whose entities the executor waits on, and runs, only while `wakes()` holds (rclpy's
    executors ask `can_execute` when they build each wait set and before each callback): a subscription or
    timer that wakes its node only when it has something to do."""

    def __init__(self, wakes):
        super().__init__()
        self.wakes = wakes

    def can_execute(self, entity):
        return self.wakes() and super().can_execute(entity)


def publisher(node, msg_type, name):
    topic, profile = TOPICS[name] if name in TOPICS else BESIDE[name]
    return node.create_publisher(msg_type, topic, profile, event_callbacks=None if name in LOUD else QUIET_PUBLISHER)


def subscription(node, msg_type, name, callback, **kwargs):
    topic, profile = TOPICS[name] if name in TOPICS else BESIDE[name]
    if name not in LOUD:
        kwargs.setdefault("event_callbacks", QUIET_SUBSCRIPTION)
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
