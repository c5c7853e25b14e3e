"""rclpy's private take_message, used only through nodes/intake.py take_all: every queued message, in order,
decoded or raw, with its message info when asked. In one process over real DDS; fails loudly if the pinned
rclpy changes that API."""
import rclpy
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message

from conftest import wait_for

from mtaps_interfaces.msg import Transition
from mtaps_ros.nodes import qos
from mtaps_ros.nodes.intake import take_all


def test_take_all_takes_every_queued_message_in_order_decoded_or_raw(ros_env, monkeypatch):
    for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR"):
        monkeypatch.setenv(name, ros_env[name])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        node = rclpy.create_node("take_all_test", context=context)
        publisher = qos.publisher(node, Transition, "transition")
        subscription = qos.subscription(node, Transition, "transition", lambda msg: None)
        wait_for(lambda: publisher.get_subscription_count() == 1 and subscription.get_publisher_count() == 1, 30,
                 message="the match")
        for step in range(5):
            publisher.publish(Transition(episode=1, step=step))
        assert publisher.wait_for_all_acked(Duration(seconds=30))        # all five in the reader's queue
        assert [msg.step for msg in take_all(subscription)] == [0, 1, 2, 3, 4]
        publisher.publish(Transition(episode=1, step=5))
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        assert [deserialize_message(cdr, Transition).step for cdr in take_all(subscription, raw=True)] == [5]
        assert list(take_all(subscription)) == []
        publisher.publish(Transition(episode=1, step=6))
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        [(cdr, info)] = take_all(subscription, raw=True, with_info=True)      # what the recorder stamps with
        assert deserialize_message(cdr, Transition).step == 6 and info["received_timestamp"] > 0
    finally:
        rclpy.shutdown(context=context)
