"""recorder: records every /mtaps/* topic of a live session into a bag (docs/DESIGN.md, Bags).

    ros2 run mtaps_ros recorder --ros-args -p output:=bags/NAME

Messages are taken as serialized CDR (no deserialise and reserialise) and held in a reorder window of half
`flush_period`: every half period the recorder takes what its subscriptions queued, writes the messages
received more than half a period ago in receive-time order as one chunk, and flushes it, so the bag is in
log-time order and a kill -9 loses at most the last `flush_period` (docs/DESIGN.md, Bags). The
topics of docs/DESIGN.md are subscribed at once, with the QoS their publishers offer by that contract, so
that a recorder started first misses nothing. The ROS graph is polled for any other topic under the
prefix (a teacher's alive topic appearing mid-session), subscribed with QoS adapted to the offers of its
publishers; a teacher joining an existing topic is matched by DDS itself. transient_local subscriptions
still get the EnvInfo and teacher events published before the recorder started. A publisher whose offer
a subscription cannot receive is reported once. Ctrl-C or SIGTERM closes the bag; after a kill -9,
`mtaps recover bags/NAME` repairs it."""
import bisect
import functools
import operator
import time

from rclpy.node import Node

from mtaps_ros.bag import qos
from mtaps_ros.bag.writer import BagExistsError, BagWriter
from mtaps_ros.core.params import RECORDER
from mtaps_ros.nodes import bag_ros, runtime
from mtaps_ros.nodes.intake import take_all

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


class ReorderWindow:
    """Messages held until they are older than the window, then released in receive-time order. Subscriptions
    are drained one after another, so a burst on one topic is taken before an earlier message on another:
    holding them back and sorting puts the file in log-time order (readers and `mcap doctor` require it)."""

    def __init__(self, window_ns):
        self.window_ns = window_ns
        self.held = []       # (receive ns, send ns, topic, cdr), in arrival order until release sorts them

    def add(self, topic, cdr, received_ns, sent_ns):
        self.held.append((received_ns, sent_ns, topic, cdr))

    def release(self, now_ns=None):
        """The held messages received before now - window (all of them with now_ns=None), oldest first;
        ties keep their arrival order."""
        self.held.sort(key=operator.itemgetter(0))
        if now_ns is None:
            released, self.held = self.held, []
            return released
        split = bisect.bisect_left(self.held, now_ns - self.window_ns, key=operator.itemgetter(0))
        released, self.held = self.held[:split], self.held[split:]
        return released


class Recorder(Node):
    """The recorder node: subscriptions taken raw, held in the reorder window, written to the bag in chunks."""
    finished = False

    def __init__(self, source):
        super().__init__("recorder")
        params = runtime.declare(self, RECORDER, source)
        output = params["output"] or default_output(time.time())
        try:
            self.writer = BagWriter(output, flush_interval_s=None, compression=params["compression"])
        except (BagExistsError, OSError) as error:
            raise runtime.BadInput(f"{source}: output: {error}") from None
        self.prefix = params["topic_prefix"]
        self.subscriptions_by_topic = {}
        self.profiles = {}          # topic -> the QoS dict subscribed with
        self.skipped = set()
        self.warned = set()
        for topic, (type_name, offer) in qos.RECORDED.items():
            if under(topic, self.prefix):
                self.subscribe(topic, type_name, [offer])
        self.poll()
        self.create_timer(params["poll_period"], self.poll)
        # a message waits at most the window plus one timer period before its chunk is on disk
        self.window = ReorderWindow(int(params["flush_period"] / 2 * 1e9))
        self.create_timer(params["flush_period"] / 2, self.flush)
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
        """Hold a message with its middleware receive and send times (log and publish time, as rosbag2),
        then every message already queued behind it: an executor wake-up costs many times a take
        (bench/bag_io.py), so a burst is drained in one."""
        self.hold(topic, cdr, info)
        self.drain(topic)

    def hold(self, topic, cdr, info):
        # an RMW that gives no receive time: stamp it now (log time must be > 0)
        received = info["received_timestamp"] or time.time_ns()
        self.window.add(topic, cdr, received, info["source_timestamp"] or received)

    def drain(self, topic):
        for cdr, info in take_all(self.subscriptions_by_topic[topic], raw=True, with_info=True):
            self.hold(topic, cdr, info)

    def flush(self, everything=False):
        """Write the messages older than the window (all of them when closing) as one chunk, on disk.
        Every queue is drained first, after reading the clock: a message received before that instant
        is then held, so nothing older than what is written can come later."""
        now_ns = None if everything else time.time_ns()
        for topic in self.subscriptions_by_topic:
            self.drain(topic)
        for received, sent, topic, cdr in self.window.release(now_ns):
            self.writer.write(topic, cdr, received, sent)
        self.writer.flush()

    def close(self):
        self.flush(everything=True)
        self.writer.close()
        if self.writer.out_of_order:
            self.get_logger().warning(f"{self.writer.out_of_order} messages arrived later than the reorder "
                                      f"window and are out of log-time order in the bag")
        counts = ", ".join(f"{t} {r.message_count}" for t, r in sorted(self.writer.topics.items()))
        self.get_logger().info(f"closed {self.writer.bag_dir}: {counts or 'no messages'}")


def build_node(options, source):
    return Recorder(source)


def main(argv=None):
    return runtime.run("recorder", __doc__, RECORDER, build_node, argv)
