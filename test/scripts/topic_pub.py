"""`ros2 topic pub` for the tests, which cannot install ros2cli: the same publisher built from the same options,
publishing the same message, so that a test runs the exact lines docs/teacher-protocol.md gives.

What Jazzy's `ros2 topic pub` does (ros2cli, ros2topic/verb/pub.py): a node `_ros2cli_<pid>` with rclpy's own
signal handling and the middleware's default discovery settings (so no `dds_profile.apply()` here); the QoS
preset `default` (reliable, volatile, keep_last 10) with each `--qos-*` option overriding one policy by its
short key; the message filled from the YAML values, `header: auto` and `stamp: now` being the publishing time,
renewed on every publish. With `--once` or `--times N` it first waits for `-w` matching subscriptions (1 unless
given), publishes, then sleeps `--keep-alive` seconds (0.1 unless given) and exits; otherwise it publishes at
`--rate` Hz (1) until stopped. An option it does not know is refused: a documented line cannot use one that the
tests do not reproduce."""
import argparse
import importlib
import os
import sys
import time

DEFAULT_WAIT_S = 0.1


def parse(argv):
    parser = argparse.ArgumentParser(prog="ros2 topic pub")
    parser.add_argument("topic_name")
    parser.add_argument("message_type")
    parser.add_argument("values", nargs="?", default="{}")
    parser.add_argument("-r", "--rate", type=float, default=1.0)
    once = parser.add_mutually_exclusive_group()
    once.add_argument("-1", "--once", action="store_true")
    once.add_argument("-t", "--times", type=int, default=0)
    parser.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None)
    parser.add_argument("--keep-alive", type=float, default=0.1)
    parser.add_argument("-n", "--node-name")
    parser.add_argument("--qos-depth", type=int)
    parser.add_argument("--qos-history")
    parser.add_argument("--qos-reliability")
    parser.add_argument("--qos-durability")
    parser.add_argument("--qos-liveliness")
    parser.add_argument("--qos-liveliness-lease-duration-seconds", type=float)
    return parser.parse_args(argv)


def profile(args):
    """The `default` preset with the --qos-* overrides, as ros2cli configures it."""
    from rclpy.duration import Duration
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSLivelinessPolicy, QoSPresetProfiles,
                           QoSReliabilityPolicy)
    qos = QoSPresetProfiles.get_from_short_key("default")
    if args.qos_history:
        qos.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_durability:
        qos.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_reliability:
        qos.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_liveliness:
        qos.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    if args.qos_liveliness_lease_duration_seconds and args.qos_liveliness_lease_duration_seconds >= 0:
        qos.liveliness_lease_duration = Duration(seconds=args.qos_liveliness_lease_duration_seconds)
    if args.qos_depth and args.qos_depth >= 0:
        qos.depth = args.qos_depth
    return qos


def message_class(type_name):
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def fill(msg, values, stamped):
    """Set the fields of `msg` from a YAML mapping; `stamped` collects the messages whose stamp is 'now'."""
    for name, value in values.items():
        current = getattr(msg, name)
        if name == "header" and value == "auto":
            stamped.append(current)
        elif name == "stamp" and value == "now":
            stamped.append(msg)
        elif isinstance(value, dict):
            fill(current, value, stamped)
        else:
            setattr(msg, name, type(current)(value) if isinstance(current, (int, float, str, bool)) else value)


def main(argv):
    import yaml
    import rclpy
    args = parse(argv)
    rclpy.init()
    node = rclpy.create_node(args.node_name or f"_ros2cli_{os.getpid()}", start_parameter_services=False)
    publisher = node.create_publisher(message_class(args.message_type), args.topic_name, profile(args))
    times = 1 if args.once else args.times
    wanted = args.wait_matching_subscriptions
    wanted = int(times != 0) if wanted is None else wanted
    while publisher.get_subscription_count() < wanted:
        time.sleep(DEFAULT_WAIT_S)
    msg, stamped = message_class(args.message_type)(), []
    fill(msg, yaml.safe_load(args.values), stamped)
    count = 0

    def publish():
        nonlocal count
        now = node.get_clock().now().to_msg()
        for holder in stamped:
            holder.stamp = now
        count += 1
        publisher.publish(msg)

    publish()
    if times != 1:
        node.create_timer(1.0 / args.rate, publish)
        while times == 0 or count < times:
            rclpy.spin_once(node)
    time.sleep(args.keep_alive)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except KeyboardInterrupt:       # Ctrl-C, as the processes fixture stops it
        pass
