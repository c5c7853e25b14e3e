"""Teach the learner from a terminal, also over ssh: `mtaps teach --id alice`, or
`ros2 run mtaps_ros human_teacher --ros-args -p teacher_id:=alice`.

It shows the grid with the agent (@), its last move, the episode, step and reward, and your feedback
count. Press '+' (or '=') when the move you see was good, '-' when it was bad, 'q' to leave: the feedback
names exactly the step on screen. It sends ARRIVE when it starts and LEAVE when you quit (q, Ctrl-C, or
SIGTERM). Use env_node's paced mode for a pace a person can follow."""
import sys

from rclpy.node import Node

from mtaps_ros.core import params as table
from mtaps_ros.nodes import qos, runtime, terminal
from mtaps_ros.nodes.presence import Presence
from mtaps_interfaces.msg import EnvInfo, Feedback, Transition

PARAMS = table.HUMAN_TEACHER
KEYS = {"+": 1, "=": 1, "-": -1}
KEY_HELP = "keys:  '+' or '=' good move   '-' bad move   'q' leave"
KEY_POLL_S = 0.05


class HumanTeacher(Node):
    def __init__(self, source, teacher_id=None):
        super().__init__("human_teacher")
        self.p = runtime.declare(self, PARAMS, source)
        self.teacher_id = teacher_id or self.p["teacher_id"] or self.get_name()
        if not qos.is_teacher_id(self.teacher_id):
            raise runtime.BadInput(f"teacher_id {terminal.sanitise(self.teacher_id)!r}: use a letter, then "
                                   "letters, digits and '_'")
        self.info = None            # (map_text, cols, start_state)
        self.shown = None           # the Transition on screen, as a dict
        self.episode_reward = 0.0
        self.counts = {1: 0, -1: 0}
        self.note = ""
        self.finished = False
        self.changed = True
        self.presence = Presence(self, self.teacher_id)
        self.feedback = qos.publisher(self, Feedback, "feedback")
        qos.subscription(self, EnvInfo, "env_info", self.on_env_info)
        qos.subscription(self, Transition, "transition", self.on_transition)
        self.presence.arrive(0, 0, "human")

    def on_env_info(self, msg):
        self.info = (msg.map_text, max(msg.cols, 1), msg.start_state)
        self.changed = True

    def on_transition(self, msg):
        if self.shown is None or msg.episode != self.shown["episode"]:
            self.episode_reward = 0.0
        self.episode_reward += msg.reward
        self.shown = {name: getattr(msg, name) for name in ("episode", "step", "state", "action", "reward",
                                                             "next_state")}
        self.shown["action"] = min(int(self.shown["action"]), 3)
        self.changed = True

    def on_key(self, key):
        if key == "q":
            self.finished = True
        elif key in KEYS:
            self.judge(KEYS[key])

    def judge(self, value):
        """Feedback on the Transition on screen: its own (episode, step, state, action)."""
        self.changed = True
        if self.shown is None:
            self.note = "nothing to judge yet"
            return
        shown = self.shown
        msg = Feedback(teacher_id=self.teacher_id, episode=shown["episode"], step=shown["step"],
                       state=shown["state"], action=shown["action"], value=value)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.feedback.publish(msg)
        self.counts[value] += 1
        self.note = f"sent {'+1' if value > 0 else '-1'} for episode {shown['episode']} step {shown['step']}"

    def screen(self):
        self.changed = False
        return terminal.CLEAR + terminal.render_view(self.teacher_id, self.info, self.shown, self.episode_reward,
                                                     self.counts, KEY_HELP, self.note)

    def close(self):
        self.presence.leave(self.shown["episode"] if self.shown else 0)


def run_teacher(teacher_id=None, argv=None):
    """The terminal loop: cbreak mode for the whole session, restored on every way out."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    argv = list(sys.argv if argv is None else argv)
    runtime.parse_command_line("human_teacher", __doc__, PARAMS, argv)
    if not sys.stdin.isatty():
        print(f"human_teacher: {terminal.NOT_A_TERMINAL}", file=sys.stderr)
        return runtime.EXIT_BAD_INPUT
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = runtime.StopRequest()       # Ctrl-C still sends SIGINT in cbreak mode; SIGTERM likewise
    node = None
    try:
        with terminal.cbreak(sys.stdin) as fd:
            node = HumanTeacher(" ".join(runtime.params_files(argv)) or "parameters", teacher_id)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not node.finished and not stop.requested:
                executor.spin_once(timeout_sec=0.0)
                key = terminal.read_key(fd, KEY_POLL_S)
                if key is not None:
                    node.on_key(key)
                if node.changed:
                    sys.stdout.write(node.screen())
                    sys.stdout.flush()
    except runtime.BadInput as error:
        print(f"human_teacher: {error}", file=sys.stderr)
        return runtime.EXIT_BAD_INPUT
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
            print(f"\nleft the session: {node.counts[1]} positive, {node.counts[-1]} negative feedback sent")
        rclpy.try_shutdown()
    return 0


def configure(parser):
    parser.add_argument("--id", required=True, help="your teacher id (letters, digits, '_'), e.g. alice")


def run(args):
    """`mtaps teach --id ID`."""
    return run_teacher(args.id, ["human_teacher"])


def main(argv=None):
    return run_teacher(argv=argv)


if __name__ == "__main__":
    sys.exit(main())
