"""A hostile or unlucky participant for the fault tests: a real rclpy process on the test's DDS domain that
sends what no well-behaved node would, and prints what it sent as one JSON line when it stops.

    rogue.py transition --next-state 1000000 | --done     a bad Transition for each Action the learner takes
    rogue.py action [--skip N]                            a stray Action for each step the env reaches (after
                                                          the first N)
    rogue.py feedback --teacher ID                        Feedback as ID for episode 10**9 and past steps
    rogue.py flood --ids 10 --rate 100 --full 1           Feedback from rogue ids, some at full rate
    rogue.py arrive --count 1000                          ARRIVEs of distinct ids in one burst
    rogue.py fuzz --teacher ID                            for each Action, a Transition and a Feedback (as ID
                                                          or a rogue) of that step with random other fields
Each mode prints "ready" once its publishers and subscriptions exist, and runs until --seconds pass or
--limit messages went out (or SIGINT/SIGTERM).

With --gate the rogue also subscribes to the learner's status, once the topic it acts on has a publisher: a
learner waiting for one more status subscriber (wait_for_subscribers) then starts only after this rogue hears
it, not after a loaded session's steps have gone."""
import argparse
import json
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mode", choices=("transition", "action", "feedback", "flood", "arrive", "fuzz"))
    parser.add_argument("--next-state", type=int, default=None)
    parser.add_argument("--done", action="store_true")
    parser.add_argument("--teacher", default="biased_right")
    parser.add_argument("--ids", type=int, default=10)
    parser.add_argument("--rate", type=float, default=100.0)
    parser.add_argument("--full", type=int, default=1)
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--limit", type=int, default=10**9)
    parser.add_argument("--skip", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--gate", action="store_true")
    args = parser.parse_args()

    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from mtaps_interfaces.msg import Action, EnvState, Feedback, LearnerStatus, TeacherEvent, Transition
    from mtaps_ros.nodes import dds_profile, qos
    from mtaps_ros.nodes.runtime import StopRequest

    dds_profile.apply()
    rclpy.init()
    stop = StopRequest()
    node = rclpy.create_node("rogue")
    sent = {"messages": 0}

    def count(publisher, msg):
        if sent["messages"] < args.limit:
            msg.header.stamp = node.get_clock().now().to_msg()
            publisher.publish(msg)
            sent["messages"] += 1

    periodic = trigger = gate = None
    if args.mode == "transition":
        transitions = qos.publisher(node, Transition, "transition")

        def on_action(msg):
            bad = Transition(episode=msg.episode, step=msg.step, state=msg.state, action=msg.action, reward=-0.5,
                             next_state=msg.state if args.next_state is None else args.next_state, done=args.done)
            count(transitions, bad)
        trigger = qos.subscription(node, Action, "action", on_action)
    elif args.mode == "action":
        actions = qos.publisher(node, Action, "action")

        seen = {"states": 0}

        def on_state(msg):
            seen["states"] += 1
            if msg.phase == EnvState.RUNNING and seen["states"] > args.skip:
                count(actions, Action(episode=msg.episode, step=msg.step, state=msg.state, action=3))
        trigger = qos.subscription(node, EnvState, "env_state", on_state)
    elif args.mode == "feedback":
        feedback = qos.publisher(node, Feedback, "feedback")

        def on_transition(msg):
            # episode 10**9, the step just applied (the state and action it had, and others), and an old one
            for episode, step, state, action in ((10**9, 0, msg.state, msg.action),
                                                 (msg.episode, msg.step, msg.state, msg.action),
                                                 (msg.episode, msg.step, (msg.state + 1) % 15, (msg.action + 1) % 4),
                                                 (max(msg.episode - 1, 0), 0, 2, 1)):
                count(feedback, Feedback(teacher_id=args.teacher, episode=episode, step=step, state=state,
                                         action=action, value=1))
        trigger = qos.subscription(node, Transition, "transition", on_transition)
    elif args.mode == "flood":
        feedback = qos.publisher(node, Feedback, "feedback")
        rogues = [f"rogue_{i}" for i in range(args.ids)]
        fast = [f"rogue_full_{i}" for i in range(args.full)]

        def slow_round():
            for teacher_id in rogues:
                count(feedback, Feedback(teacher_id=teacher_id, episode=0, step=0, state=2, action=1, value=1))
        periodic = node.create_timer(1.0 / args.rate, slow_round)
    elif args.mode == "fuzz":
        import numpy as np
        rng = np.random.default_rng(7)
        transitions = qos.publisher(node, Transition, "transition")
        feedback = qos.publisher(node, Feedback, "feedback")
        rewards = (float("nan"), float("inf"), -float("inf"), 1e308, -0.5, 1.0, 0.0)

        def on_action(msg):
            count(transitions, Transition(
                episode=msg.episode, step=msg.step, state=int(rng.integers(0, 2**32)) if rng.random() < 0.5 else
                msg.state, action=msg.action if rng.random() < 0.5 else int(rng.integers(0, 256)),
                reward=float(rng.choice(rewards)) if rng.random() < 0.5 else float(rng.normal()),
                next_state=int(rng.integers(0, 2**32)), done=bool(rng.random() < 0.5),
                truncated=bool(rng.random() < 0.5), feedback_from=[] if rng.random() < 0.5 else ["x_1", args.teacher]))
            count(feedback, Feedback(
                teacher_id=args.teacher if rng.random() < 0.5 else "rogue\x1b[2J", episode=msg.episode,
                step=msg.step if rng.random() < 0.5 else int(rng.integers(0, 2**32)),
                state=int(rng.integers(0, 2**32)), action=int(rng.integers(0, 256)),
                value=int(rng.integers(-128, 128))))
        trigger = qos.subscription(node, Action, "action", on_action)
    elif args.mode == "arrive":
        events = qos.publisher(node, TeacherEvent, "teacher_events")
        time.sleep(1.0)         # discovery: the burst itself is the test
        for i in range(min(args.count, args.limit)):
            count(events, TeacherEvent(teacher_id=f"burst_{i:04d}", kind=TeacherEvent.ARRIVE, episode=0))
        args.limit = sent["messages"]       # the burst is all: stop once it is acknowledged

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print("ready", flush=True)
    deadline = time.monotonic() + args.seconds
    while not stop.requested and time.monotonic() < deadline and sent["messages"] < args.limit:
        if args.gate and gate is None and trigger is not None and trigger.get_publisher_count() > 0:
            gate = qos.subscription(node, LearnerStatus, "status", lambda msg: None)
        if args.mode == "flood" and fast:
            for teacher_id in fast:
                count(feedback, Feedback(teacher_id=teacher_id, episode=0, step=0, state=2, action=1, value=1))
            executor.spin_once(timeout_sec=0)
        else:
            executor.spin_once(timeout_sec=0.05)
    for publisher in node.publishers:
        publisher.wait_for_all_acked(Duration(seconds=5.0))
    print(json.dumps(sent), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    del periodic


if __name__ == "__main__":
    main()
