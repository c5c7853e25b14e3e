"""What to replay from a bag and when: the topics chosen, and each message's time scaled by a rate. The
`mtaps play` command (mtaps_ros/cli/play.py) publishes them with the rclpy player (mtaps_ros/nodes/player.py)."""
from dataclasses import dataclass

from mtaps_ros.bag import qos
from mtaps_ros.bag.reader import BagReadError

# Publisher depth when the recording says none (offers seen in the graph report depth 0).
PLAY_DEPTH = 100
# The replies to the learner's Action for their (episode, step), from the env and the teachers. A replay that
# follows a live learner holds each until the learner has asked for its step, as the session did.
REPLIES = ("/mtaps/transition", "/mtaps/feedback")


def is_learner_output(topic):
    """What the learner itself publishes: a replay fed to a live learner leaves these out."""
    return topic == "/mtaps/action" or topic.startswith("/mtaps/learner/")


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


def reply_steps(messages):
    """The (episode, step) of each reply among the decoded BagMessages, in the order `schedule` plays them."""
    ordered = sorted(messages, key=lambda message: message.log_time_ns)
    return [(message.message.episode, message.message.step) for message in ordered if message.topic in REPLIES]
