"""The rclpy shell of `mtaps play`: one publisher per topic with the recorded QoS, raw CDR published on
schedule. Timing is kept against the monotonic clock from the first message, so delays do not add up."""
import signal
import time

from mtaps_ros.nodes import bag_ros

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


def play(topics, scheduled, wait_s):
    """Publish `scheduled` ((offset_s, topic, cdr) in order) on `topics` ({topic: PlayTopic}), once every topic
    with messages has a subscriber (at most `wait_s`); returns the number of messages sent per topic.
    Ctrl-C or SIGTERM stops it early, cleanly."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"now": False}
    previous = {sig: signal.signal(sig, lambda *_: stop.update(now=True)) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = rclpy.create_node("player")
    sent = {topic: 0 for topic in topics}
    try:
        publishers = {t.topic: node.create_publisher(bag_ros.message_class(t.type_name), t.topic,
                                                     bag_ros.from_dict(t.profile)) for t in topics.values()}
        wait_for_subscribers(publishers, {topic for _, topic, _ in scheduled}, wait_s, stop)
        start = time.monotonic()
        for offset_s, topic, cdr in scheduled:
            while not stop["now"] and (wait := start + offset_s - time.monotonic()) > 0:
                time.sleep(min(wait, 0.1))
            if stop["now"]:
                break
            publishers[topic].publish(cdr)
            sent[topic] += 1
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return sent
