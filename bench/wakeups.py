#!/usr/bin/env python3
"""What one executor wake-up costs a node, by the entities it holds: a node with the endpoints of
learner_node (4 publishers, 6 subscriptions, one heartbeat watch per teacher) takes one message per
wake-up from a publisher in the same process, spun with SingleThreadedExecutor.spin_once as the nodes are.
Timed side by side in one run, alternating: the endpoints with rclpy's default event handlers (two waitables
each: incompatible QoS and incompatible type warnings), and without them (nodes/qos.py QUIET_*, and the
learner's heartbeat watches), and a node with the one subscription alone. CPU microseconds per wake-up,
median of --rounds rounds.

Usage: .venv/bin/python bench/wakeups.py [--teachers 0 2 20] [--wakeups 2000] [--rounds 5]"""
import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from mtaps_ros.nodes import dds_profile, qos  # noqa: E402

import rclpy  # noqa: E402
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import Empty  # noqa: E402

from live_graph import hold_free_domain  # noqa: E402

PUBLISHERS, SUBSCRIPTIONS = 4, 6     # learner_node's data endpoints besides its heartbeat watches


def learner_shaped(name, teachers, quiet):
    """A node with learner_node's endpoint count on its own topics; returns (node, the topic it wakes on)."""
    node = Node(name)
    pub_events = PublisherEventCallbacks(use_default_callbacks=not quiet)
    sub_events = SubscriptionEventCallbacks(use_default_callbacks=not quiet)
    for i in range(PUBLISHERS):
        node.create_publisher(Empty, f"/{name}/out{i}", 10, event_callbacks=pub_events)
    for i in range(SUBSCRIPTIONS):
        node.create_subscription(Empty, f"/{name}/in{i}", lambda msg: None, 10, event_callbacks=sub_events)
    for i in range(teachers):       # the heartbeat watches: a liveliness handler, and the defaults or not
        node.create_subscription(Empty, f"/{name}/alive{i}", lambda msg: None, qos.ALIVE,
                                 event_callbacks=SubscriptionEventCallbacks(liveliness=lambda status: None,
                                                                            use_default_callbacks=not quiet))
    return node, f"/{name}/in0"


def alone(name):
    node = Node(name)
    node.create_subscription(Empty, f"/{name}/in0", lambda msg: None, 10)
    return node, f"/{name}/in0"


def cpu_per_wakeup(node, topic, wakeups):
    """CPU seconds per spin_once that handles one message."""
    source = Node(f"{node.get_name()}_source")
    publisher = source.create_publisher(Empty, topic, 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 10
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    message = Empty()
    started = time.process_time()
    for _ in range(wakeups):
        publisher.publish(message)
        executor.spin_once(timeout_sec=1.0)
    used = time.process_time() - started
    executor.remove_node(node)
    executor.shutdown()
    source.destroy_node()
    return used / wakeups


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--teachers", type=int, nargs="+", default=[0, 2, 20])
    parser.add_argument("--wakeups", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    domain, lock = hold_free_domain()       # a domain of its own, localhost only, as the other benches
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    dds_profile.apply()
    rclpy.init(args=[])
    print("CPU us per wake-up (one message), median over rounds; publish of the message included")
    print(f"{'teachers':>8} {'defaults':>9} {'quiet':>7} {'saved':>7} {'one_sub':>8}")
    for teachers in args.teachers:
        nodes = {"defaults": learner_shaped(f"d{teachers}", teachers, quiet=False),
                 "quiet": learner_shaped(f"q{teachers}", teachers, quiet=True),
                 "one_sub": alone(f"a{teachers}")}
        times = {name: [] for name in nodes}
        for _ in range(args.rounds):
            for name, (node, topic) in nodes.items():
                times[name].append(cpu_per_wakeup(node, topic, args.wakeups))
        median = {name: statistics.median(values) * 1e6 for name, values in times.items()}
        print(f"{teachers:8d} {median['defaults']:9.1f} {median['quiet']:7.1f} "
              f"{median['defaults'] - median['quiet']:7.1f} {median['one_sub']:8.1f}")
    rclpy.shutdown()
    lock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
