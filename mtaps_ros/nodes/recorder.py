"""recorder: records every /mtaps/* topic of a live session into a bag (docs/DESIGN.md, Bags).

    ros2 run mtaps_ros recorder --ros-args -p output:=bags/NAME

Messages are taken as serialized CDR (no deserialise and reserialise) and written as they arrive. The
topics of docs/DESIGN.md are subscribed at once, with the QoS their publishers offer by that contract, so
that a recorder started first misses nothing. The ROS graph is polled for any other topic under the
prefix (a teacher's alive topic appearing mid-session), subscribed with QoS adapted to the offers of its
publishers; a teacher joining an existing topic is matched by DDS itself. transient_local subscriptions
still get the EnvInfo and teacher events published before the recorder started. A publisher whose offer
a subscription cannot receive is reported once. Ctrl-C or SIGTERM closes the bag; after a kill -9,
`mtaps recover bags/NAME` repairs it."""
import functools
import time

from mtaps_ros.bag import qos
from mtaps_ros.core.params import RECORDER
from mtaps_ros.nodes import runtime

# A deep reader queue: the recorder must never be the reason a message is missing from the bag.
SUBSCRIPTION_DEPTH = 1000


def default_output(now):
    return time.strftime("bags/mtaps_%Y_%m_%d-%H_%M_%S", time.localtime(now))


def under(topic, prefix):
    return topic.startswith(prefix.rstrip("/") + "/")


def topics_to_record(names_and_types, prefix, known):
    """(topic, type) of every topic under `prefix` not in `known`, from get_topic_names_and_types();
    a topic offered with several types cannot be one channel and is left out (listed second)."""
    new, ambiguous = [], []
    for topic, types in names_and_types:
        if topic in known or not under(topic, prefix):
            continue
        (new if len(types) == 1 else ambiguous).append((topic, types[0] if len(types) == 1 else types))
    return new, ambiguous


def build_node(options, source):
    from rclpy.node import Node

    from mtaps_ros.bag.writer import BagExistsError, BagWriter
    from mtaps_ros.nodes import bag_ros

    class Recorder(Node):
        finished = False

        def __init__(self):
            super().__init__("recorder")
            params = runtime.declare(self, RECORDER, source)
            output = params["output"] or default_output(time.time())
            try:
                self.writer = BagWriter(output, flush_interval_s=params["flush_period"])
            except (BagExistsError, OSError) as error:
                raise runtime.BadInput(f"{source}: output: {error}") from None
            self.prefix = params["topic_prefix"]
            self.subscriptions_by_topic = {}
            self.profiles = {}          # topic -> the QoS dict subscribed with
            self.skipped = set()
            self.warned = set()
            for topic, (type_name, offer) in qos.TOPICS.items():
                if under(topic, self.prefix):
                    self.subscribe(topic, type_name, [offer])
            self.poll()
            self.create_timer(params["poll_period"], self.poll)
            self.create_timer(params["flush_period"], self.writer.flush)
            self.get_logger().info(f"recording {self.prefix}/* into {self.writer.bag_dir}")

        def poll(self):
            new, ambiguous = topics_to_record(self.get_topic_names_and_types(), self.prefix,
                                              set(self.subscriptions_by_topic) | self.skipped)
            for topic, types in ambiguous:
                self.skipped.add(topic)
                self.get_logger().warning(f"not recording {topic}: offered with several types {types}")
            for topic, type_name in new:
                offers = self.get_publishers_info_by_topic(topic)
                if offers:      # none: only subscribers so far, nothing to record and no QoS to match yet
                    self.subscribe(topic, type_name, [bag_ros.to_dict(info.qos_profile) for info in offers])
            for topic in set(self.profiles) - self.warned:
                for info in self.get_publishers_info_by_topic(topic):
                    problem = qos.incompatibility(self.profiles[topic], bag_ros.to_dict(info.qos_profile))
                    if problem:
                        self.warned.add(topic)
                        self.get_logger().warning(f"cannot record {topic} from {info.node_name}: {problem}")

        def subscribe(self, topic, type_name, offered):
            try:
                msg_type = bag_ros.message_class(type_name)
            except (ImportError, AttributeError, ValueError) as error:
                self.skipped.add(topic)
                self.get_logger().warning(f"not recording {topic}: no type support for {type_name} ({error})")
                return
            self.writer.add_topic(topic, type_name, offered)
            self.profiles[topic] = qos.adapted_profile(offered, SUBSCRIPTION_DEPTH)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_type, topic, functools.partial(self.receive, topic), bag_ros.from_dict(self.profiles[topic]),
                raw=True)
            self.get_logger().info(f"recording {topic} ({type_name}, {self.profiles[topic]['reliability']}, "
                                   f"{self.profiles[topic]['durability']})")

        def receive(self, topic, cdr, info):
            """Write a message with its middleware receive and send times (log and publish time, as rosbag2),
            then every message already queued behind it: an executor wake-up costs many times a take
            (bench/bag_io.py), so a burst is drained in one."""
            self.writer.write(topic, cdr, info["received_timestamp"], info["source_timestamp"])
            subscription = self.subscriptions_by_topic[topic]
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, True)) is not None:
                    self.writer.write(topic, taken[0], taken[1]["received_timestamp"], taken[1]["source_timestamp"])

        def close(self):
            self.writer.close()
            counts = ", ".join(f"{t} {r.message_count}" for t, r in sorted(self.writer.topics.items()))
            self.get_logger().info(f"closed {self.writer.bag_dir}: {counts or 'no messages'}")

    return Recorder()


def main(argv=None):
    return runtime.run("recorder", __doc__, RECORDER, build_node, argv)
