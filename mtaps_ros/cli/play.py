"""Replay a bag onto live topics, with its original timing or scaled.

    mtaps play bags/NAME [--rate R] [--topics /mtaps/transition /mtaps/feedback ...]

The recorded CDR bytes are published as they are (no decode, no re-encode), each topic with the QoS its
publishers offered when it was recorded (transient_local included: a node started during the replay still
gets the EnvInfo). Watch a recorded session in the human teacher's view, or feed it to a fresh node.
Start the listening nodes first: playing begins once every topic with messages has a subscriber (or
after --wait seconds), since messages sent before discovery would not reach them.

To feed a recorded session to a fresh learner, --follow-learner holds each Transition and Feedback until the
learner asks for its step (its Action), as the env and the teachers did live, so the learner gets every reply,
in turn, however loaded the machine; a step it asks for again is answered again."""
import sys

from mtaps_ros.bag import qos
from mtaps_ros.bag.play import REPLIES, is_learner_output, play_topics, reply_steps, schedule
from mtaps_ros.bag.reader import BagReader, BagReadError


def configure(parser):
    parser.add_argument("bag", help="a bag directory (bags/NAME) or a bare .mcap")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor: 2 plays twice as fast (default 1)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC",
                        help="play only these topics (default: all; with --follow-learner, all but the "
                             "learner's own: /mtaps/action and /mtaps/learner/*)")
    parser.add_argument("--wait", type=float, default=5.0,
                        help="wait up to this many seconds for a subscriber on every topic with messages before "
                             "playing, for discovery (default 5; 0: start at once)")
    parser.add_argument("--follow-learner", action="store_true",
                        help="hold each Transition and Feedback until a live learner asks for its step "
                             "(feeding a recorded session to a fresh learner)")
    parser.add_argument("--follow-timeout", type=float, default=10.0, metavar="S",
                        help="with --follow-learner: after S seconds without the learner asking, play the "
                             "rest on the recorded timing (default 10)")


def run(args):
    try:
        reader = BagReader(args.bag)
        wanted = args.topics
        if args.follow_learner and wanted is None:
            wanted = [topic for topic in reader.topics() if not is_learner_output(topic)]
        topics = play_topics(reader.topics(), wanted, str(args.bag))
        if args.rate <= 0:
            raise ValueError(f"--rate must be > 0, got {args.rate}")
        if args.follow_learner and any(is_learner_output(topic) for topic in topics):
            raise ValueError("--follow-learner answers a live learner: leave out what the learner publishes "
                             "(/mtaps/action, /mtaps/learner/*)")
        if args.follow_timeout <= 0:
            raise ValueError(f"--follow-timeout must be > 0, got {args.follow_timeout}")
        replies = reply_steps(reader.messages([t for t in REPLIES if t in topics])) if args.follow_learner \
            else None
    except (BagReadError, qos.QosError, ValueError, OSError) as error:
        print(f"mtaps play: {error}", file=sys.stderr)
        return 2
    from mtaps_ros.nodes.player import play   # rclpy only now: the rest of `mtaps` never needs it
    sent = play(topics, schedule(reader.messages(list(topics), raw=True), args.rate), args.wait, replies,
                args.follow_timeout)
    print(f"played {sum(sent.values())} messages from {args.bag}: "
          + ", ".join(f"{topic} {count}" for topic, count in sorted(sent.items())))
    if reader.cut:
        print(f"the bag ends in an incomplete record ({reader.cut.lost_bytes} bytes): `mtaps recover` it")
    return 0
