"""The rclpy shell of `mtaps play`: one publisher per topic with the recorded QoS, raw CDR published on
schedule. Timing is kept against the monotonic clock from the first message, so delays do not add up.

Following a live learner (`--follow-learner`), a Transition or Feedback is held until the learner has asked
for its step with an Action, and played again when the learner asks again, as the env and the teachers
answer live. Discovery and a loaded machine then cannot make the learner miss a reply or see it too early."""
import signal
import time

from mtaps_ros.bag.play import REPLIES
from mtaps_ros.nodes import bag_ros, dds_profile, qos

# How long the last reliable messages may take to be acknowledged before the player exits.
ACK_TIMEOUT_S = 5.0
# After every topic found a subscriber: time for the subscribers' side of the match to complete too.
SETTLE_S = 0.2


def wait_for_subscribers(publishers, topics, timeout_s, stop):
    """Until each of `topics` has a matched subscriber, or `timeout_s`: discovery can take seconds."""
    deadline = time.monotonic() + timeout_s
    while not stop["now"] and time.monotonic() < deadline:
        if all(publishers[topic].get_subscription_count() > 0 for topic in topics):
            time.sleep(SETTLE_S)
            return
        time.sleep(0.05)


class LearnerFollower:
    """The steps a live learner has asked for (its Actions), and the replies played for each, to play again
    when it asks again (a re-request: the learner missed one)."""

    def __init__(self, node, timeout_s):
        from mtaps_interfaces.msg import Action

        self.asked, self.played, self.timeout_s, self.following = set(), {}, timeout_s, True
        self.subscription = qos.subscription(node, Action, "action", self.on_action)

    def on_action(self, msg):
        step = (msg.episode, msg.step)
        for publisher, cdr in self.played.get(step, ()):
            publisher.publish(cdr)
        self.asked.add(step)

    def hold(self, step, executor, stop):
        """Spin until the learner has asked for `step`. After `timeout_s` without it the learner has gone its
        own way: say so once, and play the rest on the recorded timing."""
        deadline = time.monotonic() + self.timeout_s
        while self.following and step not in self.asked and not stop["now"]:
            if time.monotonic() > deadline:
                print(f"mtaps play: the learner did not ask for step {step} within {self.timeout_s:g} s; "
                      "playing the rest on the recorded timing", flush=True)
                self.following = False
            executor.spin_once(timeout_sec=0.05)


def play(topics, scheduled, wait_s, replies=None, follow_timeout_s=10.0):
    """Publish `scheduled` ((offset_s, topic, cdr) in order) on `topics` ({topic: PlayTopic}), once every topic
    with messages has a subscriber (at most `wait_s`); returns the number of messages sent per topic.
    `replies`, the (episode, step) of each reply in `scheduled` (bag.play.reply_steps), makes it follow a live
    learner. Ctrl-C or SIGTERM stops it early, cleanly."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    dds_profile.apply()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"now": False}
    previous = {sig: signal.signal(sig, lambda *_: stop.update(now=True)) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = rclpy.create_node("player")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    sent = {topic: 0 for topic in topics}
    try:
        publishers = {t.topic: node.create_publisher(bag_ros.message_class(t.type_name), t.topic,
                                                     bag_ros.from_dict(t.profile)) for t in topics.values()}
        follower = LearnerFollower(node, follow_timeout_s) if replies is not None else None
        steps = iter(replies or ())
        wait_for_subscribers(publishers, {topic for _, topic, _ in scheduled}, wait_s, stop)
        start = time.monotonic()
        for offset_s, topic, cdr in scheduled:
            step = next(steps) if follower and topic in REPLIES else None
            if step is not None:
                follower.hold(step, executor, stop)
                start = max(start, time.monotonic() - offset_s)     # held: the recorded gaps go on from now
            while not stop["now"] and (wait := start + offset_s - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=min(wait, 0.1))
            if stop["now"]:
                break
            publishers[topic].publish(cdr)
            sent[topic] += 1
            if step is not None:
                follower.played.setdefault(step, []).append((publishers[topic], cdr))
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return sent
