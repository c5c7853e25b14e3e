"""A real rclpy subscriber for play tests: subscribes (raw CDR) to /mtaps topics with the QoS of
docs/DESIGN.md and prints `GOT topic sha256 time_ns` for every message, so tests compare bytes exactly."""
import argparse
import hashlib
import time

import rclpy

from mtaps_ros.nodes import bag_ros, dds_profile, qos


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("topics", nargs="+",
                        help="KEY=pkg/msg/Type: a key of mtaps_ros.nodes.qos.TOPICS and its message type")
    args = parser.parse_args()
    dds_profile.apply()
    rclpy.init()
    node = rclpy.create_node("bag_listener")
    for spec in args.topics:
        key, type_name = spec.split("=")
        topic, profile = qos.TOPICS[key]
        node.create_subscription(bag_ros.message_class(type_name), topic,
                                 lambda cdr, topic=topic: print(f"GOT {topic} {hashlib.sha256(cdr).hexdigest()} "
                                                                f"{time.time_ns()}", flush=True),
                                 profile, raw=True)
    print("READY", flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
