"""The ROS side of mtaps_ros/markers.py: its plain Marker dicts as a visualization_msgs/MarkerArray, published
on /mtaps/markers (transient_local depth 1: a viewer that connects late still gets the latest picture), at
most once a `period` and only when the picture changed."""
from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from mtaps_ros import markers
from mtaps_ros.nodes import qos


def fill(message, values: dict):
    """Set `message`'s fields from a dict of the same shape; nested dicts fill nested messages."""
    for name, value in values.items():
        if isinstance(value, dict):
            fill(getattr(message, name), value)
        else:
            setattr(message, name, value)
    return message


def to_message(descriptions: list[dict], stamp: Time) -> MarkerArray:
    array = MarkerArray()
    for description in descriptions:
        described = dict(description)
        points = [fill(Point(), p) for p in described.pop("points", [])]
        colours = [fill(ColorRGBA(), c) for c in described.pop("colors", [])]
        msg = fill(Marker(), described)
        msg.points, msg.colors = points, colours
        msg.header.frame_id, msg.header.stamp = markers.FRAME, stamp
        array.markers.append(msg)
    return array


class MarkerPublisher:
    """Publishes the pictures `describe()` returns (None: nothing to show yet) every `period` seconds when
    they changed; period 0 publishes nothing."""

    def __init__(self, node, period: float, describe):
        self.node, self.describe, self.last, self.publisher = node, describe, None, None
        if period > 0:
            self.publisher = qos.publisher(node, MarkerArray, "markers")
            node.create_timer(period, self.publish)

    def publish(self):
        """The current picture, unless it is the one last published (also called outside the timer: the last)."""
        if self.publisher is None:
            return
        descriptions = self.describe()
        if descriptions is None or descriptions == self.last:
            return
        self.last = descriptions
        self.publisher.publish(to_message(descriptions, self.node.get_clock().now().to_msg()))

    def close(self, timeout_s: float):
        """The last picture delivered to the subscribers (the recorder) before the node goes."""
        if self.publisher is not None:
            self.publisher.wait_for_all_acked(Duration(seconds=timeout_s))
