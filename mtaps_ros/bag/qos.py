"""QoS profiles as rosbag2 (bag version 9) stores them: a YAML list of dicts with policy names as strings,
kept verbatim as the channel's `offered_qos_profiles` and in metadata.yaml. Plain dicts, no rclpy, so that
the recorder, the headless writer and `mtaps play` share one format."""
import yaml

from mtaps_ros import topics

# rmw's RMW_DURATION_INFINITE, {9223372036854 s, 775807 ns}: INT64_MAX nanoseconds.
INFINITE_NS = 2**63 - 1
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "manual_by_topic", "unknown", "best_available")
_POLICIES = {"history": HISTORY, "reliability": RELIABILITY, "durability": DURABILITY,
             "liveliness": LIVELINESS}
# duration keys of a profile dict -> the argument of profile() that sets them
DURATION_ARGUMENTS = {"deadline": "deadline_ns", "lifespan": "lifespan_ns", "liveliness_lease_duration": "lease_ns"}


class QosError(ValueError):
    """offered_qos_profiles text that is not a list of rosbag2 QoS dicts; the message says where."""


def _duration(ns):
    return {"sec": ns // 10**9, "nsec": ns % 10**9}


def duration_ns(duration):
    """{sec, nsec} -> nanoseconds."""
    return int(duration["sec"]) * 10**9 + int(duration["nsec"])


def profile(reliability="reliable", durability="volatile", depth=10, history="keep_last",
            liveliness="automatic", lease_ns=INFINITE_NS, deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS):
    """One QoS profile dict in rosbag2's version-9 layout and key order."""
    for key, value in (("history", history), ("reliability", reliability), ("durability", durability),
                       ("liveliness", liveliness)):
        if value not in _POLICIES[key]:
            raise QosError(f"QoS {key}: {value!r} is not one of {', '.join(_POLICIES[key])}")
    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": _duration(deadline_ns), "lifespan": _duration(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": _duration(lease_ns), "avoid_ros_namespace_conventions": False}


def dump_profiles(profiles):
    """The offered_qos_profiles string: the same text goes into the MCAP channel and into metadata.yaml."""
    if not profiles:
        return ""
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def load_profiles(text, where):
    """Parse an offered_qos_profiles string back into profile dicts; `where` names the bag and topic."""
    if not text:
        return []
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise QosError(f"{where}: offered_qos_profiles is not YAML: {error}") from None
    if not isinstance(items, list):
        raise QosError(f"{where}: offered_qos_profiles is not a list")
    profiles = []
    for item in items:
        try:
            profiles.append(profile(item["reliability"], item["durability"], item["depth"], item["history"],
                                    item["liveliness"], **{argument: duration_ns(item[key])
                                                           for key, argument in DURATION_ARGUMENTS.items()}))
        except (KeyError, TypeError, ValueError) as error:
            raise QosError(f"{where}: bad QoS profile {item!r}: {error}") from None
    return profiles


def adapted_profile(offered, depth):
    """One profile that every offered profile can serve (a recorder subscribing) or that stands for all of
    them (a player publishing): reliable and transient_local only when every offer is, as rosbag2 adapts,
    keep_last `depth`, the lease of the offers when they agree, else infinite. Liveliness is automatic whatever
    the offers (a teacher's heartbeat offers manual_by_topic): a recorder asking for it matches every offer,
    and a player offering it stays alive while it runs, where nobody would assert a manual one."""
    def every(key, value):
        return bool(offered) and all(p[key] == value for p in offered)

    leases = {(p["liveliness"], duration_ns(p["liveliness_lease_duration"])) for p in offered}
    lease_ns = leases.pop()[1] if len(leases) == 1 else INFINITE_NS
    return profile("reliable" if every("reliability", "reliable") else "best_effort",
                   "transient_local" if every("durability", "transient_local") else "volatile",
                   depth, "keep_last", "automatic", lease_ns)


def incompatibility(requested, offered):
    """Why a subscription with `requested` cannot receive from a publisher offering `offered`, or ""."""
    if requested["reliability"] == "reliable" and offered["reliability"] == "best_effort":
        return "it offers best_effort, the recording subscribed reliable"
    if requested["durability"] == "transient_local" and offered["durability"] == "volatile":
        return "it offers volatile, the recording subscribed transient_local"
    return ""


def offer(topic):
    """The QoS dict a live publisher of `topic` (a topics.Topic) offers."""
    return profile(durability="transient_local" if topic.transient_local else "volatile", depth=topic.depth)


# The topics of mtaps_ros/topics.py with the QoS their live publishers offer: topic -> (type, profile dict)
TOPICS = {topic.name: (topic.type_name, offer(topic)) for topic in topics.BY_KEY.values()}
# What the recorder subscribes to at once: the session's topics and those beside them (markers, pace controls).
RECORDED = TOPICS | {topic.name: (topic.type_name, offer(topic)) for topic in topics.BESIDE.values()}
