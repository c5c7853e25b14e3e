#!/usr/bin/env python3
"""The bare-rclpy baseline of a lockstep session: one process per role, the same shape as env_node,
learner_node and the oracle teachers, with the same topics, message types (Action, Feedback, Transition),
QoS and executor (a SingleThreadedExecutor spun with spin_once(0.1), as nodes/runtime.py does), and nothing
else: no learning, no checks, no status, no heartbeats, no teacher events, no timers.

One lockstep step, as in a session: the learner publishes an Action naming every teacher, each teacher
answers it with a Feedback, the env publishes the Transition once it holds every teacher's Feedback on the
step (or after FEEDBACK_TIMEOUT_S, counted), and the learner, once it holds the Transition and the Feedback
of its feedback_from, "applies" them (the time from each Feedback's header stamp to then is recorded, as
learner_node records it) and sends the next Action. Episodes are `episode_length` steps long.

    bare_graph.py env --episode-length L
    bare_graph.py teacher ID
    bare_graph.py learner --teachers ID... --steps N --episode-length L --out FILE.json [--in-turn]

The learner starts once its Action reaches the env and every teacher and it hears every teacher's Feedback
publisher, writes FILE.json (latencies, steps) after the last step and exits; env and teachers run until
SIGINT. With --in-turn the Action names one teacher at a time, each for an equal share of the steps in the
order given (the demo session's switch from one teacher to the next). bench/nodes_session.py and
bench/many_teachers.py run it beside the real nodes."""
import argparse
import copy
import json
import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from mtaps_ros.nodes import dds_profile, qos  # noqa: E402  (the nodes' QoS table and DDS profile)
from mtaps_ros.nodes.intake import QUEUE_DEPTH  # noqa: E402

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from mtaps_interfaces.msg import Action, Feedback, Transition  # noqa: E402

FEEDBACK_TIMEOUT_S = 2.0      # env_node's default feedback_timeout: a lost Feedback does not hang the graph
SPIN_TIMEOUT_S = 0.1          # as nodes/runtime.py


def feedback_subscription(node, callback):
    """The Feedback subscription with the depth the nodes' intake gives it (nodes/intake.py)."""
    topic, profile = qos.TOPICS["feedback"]
    deep = copy.copy(profile)
    deep.depth = QUEUE_DEPTH
    return node.create_subscription(Feedback, topic, callback, deep)


class BareEnv(Node):
    def __init__(self, episode_length):
        super().__init__("bare_env")
        self.episode_length = episode_length
        self.pending, self.answers, self.deadline, self.timeouts = None, set(), None, 0
        self.transitions = qos.publisher(self, Transition, "transition")
        qos.subscription(self, Action, "action", self.on_action)
        feedback_subscription(self, self.on_feedback)

    def on_action(self, msg):
        self.pending, self.deadline = msg, time.monotonic() + FEEDBACK_TIMEOUT_S
        self.step_if_answered()

    def on_feedback(self, msg):
        self.answers.add((msg.teacher_id, msg.episode, msg.step))
        self.step_if_answered()

    def answered(self):
        p = self.pending
        return [t for t in p.present_teachers if (t, p.episode, p.step) in self.answers]

    def step_if_answered(self, timed_out=False):
        if self.pending is None:
            return
        answered = self.answered()
        if len(answered) < len(self.pending.present_teachers) and not timed_out:
            return
        p = self.pending
        done = p.step + 1 >= self.episode_length
        msg = Transition(episode=p.episode, step=p.step, state=p.state, action=p.action, reward=-0.5,
                         next_state=p.state, done=done, truncated=False, feedback_from=answered)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pending, self.answers = None, set()
        self.transitions.publish(msg)

    def check_deadline(self):
        if self.pending is not None and time.monotonic() >= self.deadline:
            self.timeouts += 1
            self.step_if_answered(timed_out=True)


class BareTeacher(Node):
    def __init__(self, teacher_id):
        super().__init__(teacher_id)
        self.teacher_id = teacher_id
        self.feedback = qos.publisher(self, Feedback, "feedback")
        qos.subscription(self, Action, "action", self.on_action)

    def on_action(self, msg):
        if self.teacher_id not in msg.present_teachers:
            return
        reply = Feedback(teacher_id=self.teacher_id, episode=msg.episode, step=msg.step, state=msg.state,
                         action=msg.action, value=1)
        reply.header.stamp = self.get_clock().now().to_msg()
        self.feedback.publish(reply)


class BareLearner(Node):
    def __init__(self, teachers, steps, episode_length, in_turn=False):
        super().__init__("bare_learner")
        self.teachers, self.steps, self.episode_length, self.in_turn = list(teachers), steps, episode_length, in_turn
        self.taken, self.started, self.finished = 0, False, False
        self.turn, self.transition, self.held = None, None, {}
        self.latencies = []
        self.actions = qos.publisher(self, Action, "action")
        qos.subscription(self, Transition, "transition", self.on_transition)
        self.feedback = feedback_subscription(self, self.on_feedback)

    def start_if_ready(self):
        if not self.started and self.actions.get_subscription_count() >= len(self.teachers) + 1 \
                and self.feedback.get_publisher_count() >= len(self.teachers):
            self.started = True
            self.act(0, 0)

    def act(self, episode, step):
        self.turn, self.transition, self.held = (episode, step), None, {}
        present = self.teachers
        if self.in_turn:
            present = [self.teachers[self.taken * len(self.teachers) // self.steps]]
        msg = Action(episode=episode, step=step, state=0, action=self.taken % 4, present_teachers=present)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.actions.publish(msg)

    def on_feedback(self, msg):
        if (msg.episode, msg.step) == self.turn:
            self.held.setdefault(msg.teacher_id, msg)
            self.learn_if_complete()

    def on_transition(self, msg):
        if (msg.episode, msg.step) == self.turn:
            self.transition = msg
            self.learn_if_complete()

    def learn_if_complete(self):
        msg = self.transition
        if msg is None or not set(msg.feedback_from) <= set(self.held):
            return
        now = time.time()
        for feedback in self.held.values():
            stamp = feedback.header.stamp
            self.latencies.append(now - (stamp.sec + stamp.nanosec * 1e-9))
        self.taken += 1
        if self.taken >= self.steps:
            self.turn, self.finished = None, True
        elif msg.done:
            self.act(msg.episode + 1, 0)
        else:
            self.act(msg.episode, msg.step + 1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("role", choices=["env", "teacher", "learner"])
    parser.add_argument("teacher_id", nargs="?", help="teacher: its id (the node name)")
    parser.add_argument("--teachers", nargs="*", default=[], help="learner: the teacher ids it names")
    parser.add_argument("--steps", type=int, default=1000, help="learner: steps to take (1000)")
    parser.add_argument("--episode-length", type=int, default=4, help="steps an episode (4)")
    parser.add_argument("--out", help="learner: write the latencies and steps here (JSON)")
    parser.add_argument("--in-turn", action="store_true", help="learner: name one teacher at a time, in turn")
    args = parser.parse_args(argv)
    if args.role == "teacher" and not args.teacher_id:
        parser.error("teacher: give its id")
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    dds_profile.apply()         # the nodes' discovery and heartbeat settings: the same graph but for the nodes
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    if args.role == "env":
        node = BareEnv(args.episode_length)
    elif args.role == "teacher":
        node = BareTeacher(args.teacher_id)
    else:
        node = BareLearner(args.teachers, args.steps, args.episode_length, args.in_turn)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while rclpy.ok() and not stop and not getattr(node, "finished", False):
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        if args.role == "learner":
            node.start_if_ready()
        elif args.role == "env":
            node.check_deadline()
    if args.role == "learner" and args.out:
        Path(args.out).write_text(json.dumps({"steps": node.taken, "latencies": node.latencies}))
    if args.role == "env" and node.timeouts:
        print(f"bare env: {node.timeouts} steps taken without every Feedback (timeout)", flush=True)
    node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
