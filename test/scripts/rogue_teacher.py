"""A hostile participant against teacher authentication (issue 8), a real rclpy process on the test's domain:

    rogue_teacher.py --teacher biased_right --intruder intruder --leave-at-episode 6

- for each Action naming --teacher: Feedback under its id on that very step, unsigned (all-zero tag), with a
  made-up tag, and the genuine teacher's last signed Feedback replayed as captured and with its value flipped;
- at the first Action it sees of episode --leave-at-episode or later (so also when it was matched late): a
  LEAVE under --teacher, unsigned and with a made-up tag, and its captured signed ARRIVE replayed;
- at start and at that Action: ARRIVE of --intruder, an id the session does not name (with a
  heartbeat of its own, so it is alive), and Feedback from it on every Action;
- with --fake-env-info, before all that: an EnvInfo of the session's map with another nonce (transient_local,
  like the env's), after which a teacher that took it would sign with the wrong nonce.
It prints what it sent, by kind, as one JSON line when it stops (SIGINT/SIGTERM or --seconds)."""
import argparse
import json
import random
import time
from collections import Counter


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--teacher", default="biased_right")
    parser.add_argument("--intruder", default="intruder")
    parser.add_argument("--leave-at-episode", type=int, default=6)
    parser.add_argument("--fake-env-info", metavar="MAP", help="publish a fake EnvInfo of this map first")
    parser.add_argument("--seconds", type=float, default=600.0)
    args = parser.parse_args()

    import numpy as np
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Empty
    from mtaps_interfaces.msg import Action, EnvInfo, Feedback, TeacherEvent
    from mtaps_ros.nodes import dds_profile, qos
    from mtaps_ros.nodes.runtime import StopRequest

    dds_profile.apply()
    rclpy.init()
    stop = StopRequest()
    node = rclpy.create_node("rogue_teacher")
    feedback = qos.publisher(node, Feedback, "feedback")
    events = qos.publisher(node, TeacherEvent, "teacher_events")
    node.create_publisher(Empty, qos.alive_topic(args.intruder), qos.ALIVE)        # the intruder looks alive
    sent, seen = Counter(), {"feedback": None, "arrive": None, "left": False}
    made_up = random.Random(1)

    def fake_tag():
        return np.frombuffer(bytes(made_up.randrange(256) for _ in range(32)), dtype=np.uint8).copy()

    def send(publisher, msg, kind):
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)
        sent[kind] += 1

    def arrive_intruder(episode):
        send(events, TeacherEvent(teacher_id=args.intruder, kind=TeacherEvent.ARRIVE, episode=episode,
                                  description="intruder"), "intruder ARRIVE")

    def on_feedback(msg):
        if msg.teacher_id == args.teacher and any(msg.tag) and msg.sequence < 2**62:     # not one of ours
            seen["feedback"] = msg

    def on_event(msg):
        if msg.teacher_id == args.teacher and msg.kind == TeacherEvent.ARRIVE and any(msg.tag) and msg.sequence < 2**62:
            seen["arrive"] = msg

    def on_action(msg):
        step = dict(episode=msg.episode, step=msg.step, state=msg.state, action=msg.action)
        if args.teacher in msg.present_teachers:
            send(feedback, Feedback(teacher_id=args.teacher, value=-1, **step), "unsigned feedback")
            send(feedback, Feedback(teacher_id=args.teacher, value=-1, sequence=2**63, tag=fake_tag(), **step),
                 "forged feedback")
            captured = seen["feedback"]
            if captured is not None:
                send(feedback, captured, "replayed")
                captured.value = -captured.value if captured.value else 1
                send(feedback, captured, "altered replay")
                seen["feedback"] = None
        send(feedback, Feedback(teacher_id=args.intruder, value=1, **step), "intruder feedback")
        if msg.episode >= args.leave_at_episode and not seen["left"]:
            seen["left"] = True
            for tag in (None, fake_tag()):
                leave = TeacherEvent(teacher_id=args.teacher, kind=TeacherEvent.LEAVE, episode=msg.episode)
                if tag is not None:
                    leave.sequence, leave.tag = 2**62, tag
                send(events, leave, "forged LEAVE")
            if seen["arrive"] is not None:
                send(events, seen["arrive"], "replayed ARRIVE")
            arrive_intruder(msg.episode)

    qos.subscription(node, Action, "action", on_action)
    qos.subscription(node, Feedback, "feedback", on_feedback)
    qos.subscription(node, TeacherEvent, "teacher_events", on_event)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    if args.fake_env_info:
        from mtaps_ros.core.config import resolve_map
        from mtaps_ros.core.gridworld import load_map, true_q
        grid = load_map(resolve_map(args.fake_env_info))
        info = qos.publisher(node, EnvInfo, "env_info")
        send(info, EnvInfo(map_name=grid.name, map_text=grid.text, rows=grid.rows, cols=grid.cols,
                           num_actions=grid.num_actions, start_state=grid.start, max_moves=40, gamma=0.9,
                           true_q=true_q(grid, 0.9).ravel().tolist(), session_nonce=[0] * 16), "fake EnvInfo")
    arrive_intruder(0)                  # transient_local: a learner started later gets it too
    print("ready", flush=True)
    deadline = time.monotonic() + args.seconds
    while not stop.requested and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    for publisher in (feedback, events):
        publisher.wait_for_all_acked(Duration(seconds=5.0))
    print(json.dumps(dict(sent)), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
