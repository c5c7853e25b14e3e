"""A stand-in for live nodes in recorder, recover and bench runs: a real rclpy process publishing real
messages with the QoS of docs/DESIGN.md, printing `SENT topic step time_ns` for every message it publishes.

  session: EnvInfo and an ARRIVE event at once (transient_local, before anyone listens), then, once a
           subscriber matched /mtaps/action, `--count` Actions at `--rate` Hz (0: as fast as possible).
  teacher: a teacher joining mid-session: its alive topic (new to the graph) and `--count` Feedbacks."""
import argparse
import sys
import time

import rclpy
from rclpy.node import Node

from mtaps_interfaces.msg import Action, EnvInfo, Feedback, TeacherEvent
from mtaps_ros.nodes import dds_profile, qos


def sent(topic, step):
    print(f"SENT {topic} {step} {time.time_ns()}", flush=True)


def wait_matched(node, publisher, timeout=20.0):
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            sys.exit(f"no subscriber matched {publisher.topic_name} within {timeout}s")
        rclpy.spin_once(node, timeout_sec=0.02)


def pace(rate, index, start):
    """Keep to `rate` on average; sleeping only when more than 1 ms ahead lets messages go in small bursts,
    as a busy node sends them, instead of paying a sleep per message."""
    if rate > 0 and (ahead := start + index / rate - time.monotonic()) > 0.001:
        time.sleep(ahead)


def session(node, args):
    env_info = node.create_publisher(EnvInfo, *qos.TOPICS["env_info"])
    events = node.create_publisher(TeacherEvent, *qos.TOPICS["teacher_events"])
    actions = node.create_publisher(Action, *qos.TOPICS["action"])
    env_info.publish(EnvInfo(map_name="env_a", rows=2, cols=2, num_actions=4, gamma=0.9, true_q=[0.5] * 16))
    sent(env_info.topic_name, 0)
    events.publish(TeacherEvent(teacher_id="biased_right", kind=TeacherEvent.ARRIVE, description="model: biased"))
    sent(events.topic_name, 0)
    wait_matched(node, actions)
    start = time.monotonic()
    for step in range(args.count):
        actions.publish(Action(episode=step // 40, step=step, state=step % 16, action=step % 4,
                               present_teachers=["biased_right"]))
        sent(actions.topic_name, step)
        pace(args.rate, step + 1, start)


def teacher(node, args):
    alive = node.create_publisher(Feedback, qos.alive_topic(args.teacher_id), qos.ALIVE)
    feedback = node.create_publisher(Feedback, *qos.TOPICS["feedback"])
    wait_matched(node, alive)      # the recorder found the new topic by polling the graph
    wait_matched(node, feedback)
    start = time.monotonic()
    for step in range(args.count):
        feedback.publish(Feedback(teacher_id=args.teacher_id, episode=0, step=step, value=1))
        sent(feedback.topic_name, step)
        alive.publish(Feedback(teacher_id=args.teacher_id, step=step))
        sent(alive.topic_name, step)
        pace(args.rate, step + 1, start)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("role", choices=("session", "teacher"))
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--rate", type=float, default=200.0, help="messages a second; 0: as fast as possible")
    parser.add_argument("--teacher-id", default="late_teacher")
    parser.add_argument("--linger", type=float, default=1.0, help="seconds to stay up after the last message")
    args = parser.parse_args()
    dds_profile.apply()
    rclpy.init()
    node = Node(f"bag_publisher_{args.role}")
    {"session": session, "teacher": teacher}[args.role](node, args)
    print("DONE", flush=True)
    end = time.monotonic() + args.linger
    while time.monotonic() < end:     # stay reachable so reliable delivery can finish
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
