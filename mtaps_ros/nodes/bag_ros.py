"""rclpy QoSProfile <-> the plain QoS dicts bags store (mtaps_ros/bag/qos.py), for the recorder and the
player: the graph reports what publishers offer, a bag keeps it, a replay offers it again."""
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from mtaps_ros.bag import qos

_POLICIES = {"history": HistoryPolicy, "reliability": ReliabilityPolicy, "durability": DurabilityPolicy,
             "liveliness": LivelinessPolicy}
_DURATIONS = {"deadline": "deadline_ns", "lifespan": "lifespan_ns", "liveliness_lease_duration": "lease_ns"}


def to_dict(profile):
    """A QoSProfile (as get_publishers_info_by_topic reports it) -> bag QoS dict."""
    return qos.profile(**{key: getattr(profile, key).name.lower() for key in _POLICIES}, depth=profile.depth,
                       **{name: getattr(profile, key).nanoseconds for key, name in _DURATIONS.items()})


def from_dict(profile):
    """A bag QoS dict -> QoSProfile, infinite durations left at rmw's default."""
    durations = {key: Duration(nanoseconds=qos.duration_ns(profile[key])) for key in _DURATIONS
                 if qos.duration_ns(profile[key]) != qos.INFINITE_NS}
    return QoSProfile(**{key: policy[profile[key].upper()] for key, policy in _POLICIES.items()},
                      depth=profile["depth"], **durations)
