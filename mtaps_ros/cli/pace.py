"""Pause, resume or start the paced session on this ROS_DOMAIN_ID: `mtaps pace pause|resume|start`.

Sends the command on /mtaps/env/control (mtaps_interfaces/msg/PaceControl) once env_node hears this
command, and waits until the env's EnvState shows it: PAUSED after pause, RUNNING after resume or start
(start: a session with `start: ready` that waits for its people). Exit 0 when the env shows it, 1 when no
env answered within --wait seconds or the session is over or lockstep, 2 for bad input. The people teaching see PAUSED on their screens."""
import sys
import time

COMMANDS = ("pause", "resume", "start")
DEFAULT_WAIT_S = 10.0


def configure(parser):
    parser.add_argument("command", choices=COMMANDS, help="pause, resume, or start a session waiting to be started")
    parser.add_argument("--wait", type=float, default=DEFAULT_WAIT_S,
                        help=f"seconds to wait for the env to show it ({DEFAULT_WAIT_S:g})")
    parser.add_argument("--sender", default="experimenter", help="who sends it, for the env's log (experimenter)")


def run(args):
    if not args.wait > 0:
        print(f"mtaps pace: --wait {args.wait}: give a positive number of seconds", file=sys.stderr)
        return 2
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from mtaps_interfaces.msg import EnvState, PaceControl
    from mtaps_ros import protocol, topics
    from mtaps_ros.nodes import dds_profile, qos
    from mtaps_ros.nodes.human_teacher import heard_by

    command = {"pause": PaceControl.PAUSE, "resume": PaceControl.RESUME, "start": PaceControl.START}[args.command]
    wanted = protocol.PAUSED if args.command == "pause" else protocol.RUNNING
    dds_profile.apply()
    rclpy.init(args=[])
    node = rclpy.create_node("mtaps_pace")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states = []
    qos.subscription(node, EnvState, "env_state", states.append)
    publisher = qos.publisher(node, PaceControl, "pace")
    deadline = time.monotonic() + args.wait
    sent = False
    try:
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if states and states[-1].phase == protocol.FINISHED:
                print("mtaps pace: the session is over", file=sys.stderr)
                return 1
            if states and states[-1].step_period == 0:
                print("mtaps pace: the session is lockstep (it steps on its teachers' answers): only a paced "
                      "session pauses", file=sys.stderr)
                return 1
            if not sent and heard_by(node, publisher, topics.PACE.name, topics.ENV_STATE.name):
                msg = PaceControl(command=command, sender=args.sender)
                msg.header.stamp = node.get_clock().now().to_msg()
                publisher.publish(msg)
                publisher.wait_for_all_acked(Duration(seconds=2.0))
                sent = True
            if sent and states and states[-1].phase == wanted:
                state = states[-1]
                print(f"the session is {protocol.PHASE_NAMES[wanted].lower()} at episode {state.episode}, "
                      f"step {state.step}", flush=True)
                return 0
        print(f"mtaps pace: no env_node on this ROS_DOMAIN_ID {'showed' if sent else 'heard'} {args.command} "
              f"within {args.wait:g} s", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
