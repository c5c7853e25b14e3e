"""Replay a bag onto live topics, with its original timing or scaled.

    mtaps play bags/NAME [--rate R] [--topics /mtaps/transition /mtaps/feedback ...]

The recorded CDR bytes are published as they are (no decode, no re-encode), each topic with the QoS its
publishers offered when it was recorded (transient_local included: a node started during the replay still
gets the EnvInfo). Watch a recorded session in the human teacher's view, or feed it to a fresh node.
Start the listening nodes first: playing begins once every topic with messages has a subscriber (or
after --wait seconds), since messages sent before discovery would not reach them."""
import sys
from dataclasses import dataclass

from mtaps_ros.bag import qos
from mtaps_ros.bag.reader import BagReader, BagReadError

# Publisher depth when the recording says none (offers seen in the graph report depth 0).
PLAY_DEPTH = 100


@dataclass
class PlayTopic:
    topic: str
    type_name: str
    profile: dict         # the QoS dict to publish with


def play_topics(topics, wanted=None, where="bag"):
    """PlayTopic per recorded topic (of `wanted`, when given): the recorded offers adapted into one profile."""
    if wanted is not None:
        missing = sorted(set(wanted) - set(topics))
        if missing:
            raise BagReadError(f"{where}: no topic {', '.join(missing)} (it has {', '.join(sorted(topics))})")
    chosen = {}
    for topic, record in sorted(topics.items()):
        if wanted is not None and topic not in wanted:
            continue
        offered = qos.load_profiles(record.offered_qos_profiles, f"{where}: {topic}")
        depth = max((p["depth"] for p in offered), default=0) or PLAY_DEPTH
        chosen[topic] = PlayTopic(topic, record.type_name, qos.adapted_profile(offered, depth))
    return chosen


def schedule(messages, rate):
    """(seconds after the first message, topic, CDR bytes) for each BagMessage, in log-time order (a
    recorder writes a burst topic by topic, so file order is not receive order), gaps divided by `rate` (> 0).
    Equal times keep their bag order."""
    ordered = sorted(messages, key=lambda message: message.log_time_ns)
    first = ordered[0].log_time_ns if ordered else 0
    return [((message.log_time_ns - first) / 1e9 / rate, message.topic, message.message) for message in ordered]


def configure(parser):
    parser.add_argument("bag", help="a bag directory (bags/NAME) or a bare .mcap")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor: 2 plays twice as fast (default 1)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics (default: all)")
    parser.add_argument("--wait", type=float, default=5.0,
                        help="wait up to this many seconds for a subscriber on every topic with messages before "
                             "playing, for discovery (default 5; 0: start at once)")


def run(args):
    try:
        reader = BagReader(args.bag)
        topics = play_topics(reader.topics(), args.topics, str(args.bag))
        if args.rate <= 0:
            raise ValueError(f"--rate must be > 0, got {args.rate}")
    except (BagReadError, qos.QosError, ValueError, OSError) as error:
        print(f"mtaps play: {error}", file=sys.stderr)
        return 2
    from mtaps_ros.nodes.player import play   # rclpy only now: the rest of `mtaps` never needs it
    sent = play(topics, schedule(reader.messages(list(topics), raw=True), args.rate), args.wait)
    print(f"played {sum(sent.values())} messages from {args.bag}: "
          + ", ".join(f"{topic} {count}" for topic, count in sorted(sent.items())))
    if reader.cut:
        print(f"the bag ends in an incomplete record ({reader.cut.lost_bytes} bytes): `mtaps recover` it")
    return 0
