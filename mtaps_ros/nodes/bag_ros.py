"""What the ROS shells of recording and replaying share: rclpy QoSProfile <-> the plain QoS dicts bags store
(mtaps_ros/bag/qos.py), since the graph reports what publishers offer, a bag keeps it and a replay offers it
again; and the generated class of a type name, whose type support rclpy needs even for raw CDR."""
import importlib

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from mtaps_ros.bag import qos

_POLICIES = {"history": HistoryPolicy, "reliability": ReliabilityPolicy, "durability": DurabilityPolicy,
             "liveliness": LivelinessPolicy}


def to_dict(profile):
    """A QoSProfile (as get_publishers_info_by_topic reports it) -> bag QoS dict."""
    return qos.profile(**{key: getattr(profile, key).name.lower() for key in _POLICIES}, depth=profile.depth,
                       **{name: getattr(profile, key).nanoseconds for key, name in qos.DURATION_ARGUMENTS.items()})


def from_dict(profile):
    """A bag QoS dict -> QoSProfile, infinite durations left at rmw's default."""
    durations = {key: Duration(nanoseconds=qos.duration_ns(profile[key])) for key in qos.DURATION_ARGUMENTS
                 if qos.duration_ns(profile[key]) != qos.INFINITE_NS}
    return QoSProfile(**{key: policy[profile[key].upper()] for key, policy in _POLICIES.items()},
                      depth=profile["depth"], **durations)


def message_class(type_name):
    """The generated Python class of 'pkg/msg/Type'."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)
