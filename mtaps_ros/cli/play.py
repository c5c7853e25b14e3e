"""Replay a bag onto live topics, with its original timing or scaled.

    mtaps play bags/NAME [--rate R] [--topics /mtaps/transition /mtaps/feedback ...]

The recorded CDR bytes are published as they are (no decode, no re-encode), each topic with the QoS its
publishers offered when it was recorded (transient_local included: a node started during the replay still
gets the EnvInfo). Watch a recorded session in the human teacher's view, or feed it to a fresh node.
Start the listening nodes first: playing begins once every topic with messages has a subscriber (or
after --wait seconds), since messages sent before discovery would not reach them."""
import sys

from mtaps_ros.bag import qos
from mtaps_ros.bag.play import play_topics, schedule
from mtaps_ros.bag.reader import BagReader, BagReadError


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
