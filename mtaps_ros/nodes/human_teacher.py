"""Teach the learner from a terminal, also over ssh: `mtaps teach --id alice --key alice.key`, or
`ros2 run mtaps_ros human_teacher --ros-args -p teacher_id:=alice -p key_file:=alice.key`. The key file
comes from the session's operator (`mtaps keys create`); it signs what you send (docs/security.md).

The screen states the task, the legend and the keys, and shows the grid with the robot (@) and its trail (*),
its last move, the episode and its reward (the env's, the same for every teacher), how long the move stays
(paced sessions), goals and holes, who else teaches, and your feedback. Press '+' (or '=') for a good move,
'-' for a bad one, 'u' to undo your last key, 'r' when you are ready (a session that waits for its people to
be ready shows it: the env's `start: ready`), 'q' to leave. A paused session says so. A press is credited
to the move you were judging: one drawn on your screen a reaction delay before it (credit_earliest to
credit_latest seconds; the rule is in mtaps_ros/credit.py), not necessarily the one shown at the press.

It sends ARRIVE (at the episode the env is in) once the learner hears it, and counts keys once the learner's
status lists it present (no key is refused as coming from a teacher the learner does not know yet), and LEAVE
when you quit (q, Ctrl-C, SIGTERM, or closing the terminal window: SIGHUP) or the session ends. An id that
is empty, or that another teacher in the session already has, is refused. Every key, with what was on screen
and what it became, goes to /mtaps/teachers/<id>/keys (the study log the recorder records)."""
import signal
import sys
import time
from collections import deque

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mtaps_ros import topics
from mtaps_ros.core import params as table
from mtaps_ros.credit import CreditWindow, credited_index
from mtaps_ros.nodes import dds_profile, qos, runtime, terminal
from mtaps_ros.nodes.admission import MessageSigner
from mtaps_ros.nodes.presence import Presence, already_teaching
from mtaps_interfaces.msg import EnvInfo, EnvState, Feedback, KeyPress, LearnerStatus, PaceControl, TeacherEvent, Transition

PARAMS = table.HUMAN_TEACHER + table.TEACHER_AUTH + table.NONCE
DEFAULT_NODE_NAME = "human_teacher"
VALUES = {"+": 1, "=": 1, "-": -1}
UNDO_KEYS = ("u", "\x7f", "\x08")         # u, Backspace (DEL or ^H)
LEAVE_KEYS = ("q",)
READY_KEYS = ("r",)
KEY_HELP = "Keys:   + or = good move   - bad move   u undo your last key   r ready   q leave"
READY_WAIT = "PAUSED: the session starts when everyone is ready. Press r when you are ready."
READY_SENT = "PAUSED: you said you are ready; waiting for the others or the experimenter to start."
PAUSED = "PAUSED by the experimenter: the robot waits. Your keys still count for the moves shown."
KEY_POLL_S = 0.05
READY_POLL_S = 0.1
OUTCOME_HOLD_S = 3.0          # a goal, a hole or the end of an episode stays announced this long
MOVES_KEPT = 64               # drawn moves a press can still be credited to (the window is a few seconds)
ACK_TIMEOUT_S = 2.0
SPIN_BATCH = 100              # callbacks taken at most between two looks at the keyboard
# The study log: transient_local with a deep history, so a recorder that finds the topic late still gets it all.
KEYS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
MOVE_FIELDS = ("episode", "step", "state", "action", "reward", "next_state", "done", "truncated")
SIGN = {1: "+1", -1: "-1"}


def keys_topic(teacher_id):
    """The teacher's study log topic: every key pressed and what it became."""
    return f"/mtaps/teachers/{teacher_id}/keys"


def heard_by(node, publisher, topic, reader_publishes):
    """The node that publishes `reader_publishes` (the learner: its status; the env: its state) subscribes to
    `topic`, and every discovered subscriber of `topic` is matched to `publisher`: a message sent now reaches it."""
    readers_of = {(i.node_name, i.node_namespace) for i in node.get_publishers_info_by_topic(reader_publishes)}
    readers = node.get_subscriptions_info_by_topic(topic)
    return (any((r.node_name, r.node_namespace) in readers_of for r in readers)
            and publisher.get_subscription_count() >= len(readers))


def choose_id(given, parameter, node_name):
    """The teacher id: --id, else the teacher_id parameter, else a remapped node name; refused when empty
    or not a ROS name token (it names the node's topics)."""
    chosen = given if given is not None else (parameter or (node_name if node_name != DEFAULT_NODE_NAME else ""))
    if not chosen:
        raise runtime.BadInput("the teacher id is empty: give one with --id NAME (mtaps teach) or "
                               "-p teacher_id:=NAME (human_teacher)")
    if not qos.is_teacher_id(chosen):
        raise runtime.BadInput(f"teacher_id {terminal.sanitise(chosen)!r}: use a letter, then "
                               "letters, digits and '_'")
    return chosen


class HumanTeacher(Node):
    def __init__(self, source, teacher_id=None, key_file=None):
        super().__init__(DEFAULT_NODE_NAME)
        self.p = runtime.declare(self, PARAMS, source)
        self.teacher_id = choose_id(teacher_id, self.p["teacher_id"], self.get_name())
        # Feedback, ARRIVE and LEAVE signed with this person's key (--key, else key_file), once EnvInfo came
        self.signer = MessageSigner(self.teacher_id, key_file if key_file is not None else self.p["key_file"],
                                    self.p["session_nonce"])
        try:
            self.window = CreditWindow(self.p["credit_earliest"], self.p["credit_latest"])
        except ValueError as error:
            raise runtime.BadInput(f"{source}: {error}") from None
        self.info = None              # EnvInfo
        self.env = None               # the latest EnvState, and when it came (monotonic)
        self.env_at = None
        self.latest = None            # the newest Transition (a dict), drawn or not yet
        self.moves = deque(maxlen=MOVES_KEPT)   # [(move dict, monotonic time it was first drawn)]
        self.trail = []               # states the robot left this episode, as drawn
        self.outcome, self.outcome_until = "", 0.0
        self.present = {}             # teacher id -> description, from the events topic
        self.presses = []             # Feedback sent and not undone: what 'u' takes back, last first
        self.counts = {1: 0, -1: 0, "undone": 0}
        self.last_key = ""
        self.status = "connecting: waiting for the session (env and learner) ..."
        self.presence = None          # created at ARRIVE
        self.joined = False           # the learner's status listed this teacher present: keys count from now on
        self.session_over = False
        self.ready_sent = False       # READY sent to a session waiting for its people
        self.finished = False
        self.exit_code = 0
        self.worked = False           # a callback ran since the loop last looked
        self.feedback = qos.publisher(self, Feedback, "feedback")
        self.key_log = self.create_publisher(KeyPress, keys_topic(self.teacher_id), KEYS_QOS)
        self.pace = qos.publisher(self, PaceControl, "pace")
        qos.subscription(self, EnvInfo, "env_info", self.took(self.on_env_info))
        qos.subscription(self, EnvState, "env_state", self.took(self.on_env_state))
        qos.subscription(self, Transition, "transition", self.took(self.on_transition))
        qos.subscription(self, TeacherEvent, "teacher_events", self.took(self.on_teacher_event))
        self.learner_status = qos.subscription(self, LearnerStatus, "status", self.took(self.on_learner_status))
        self.ready_poll = self.create_timer(READY_POLL_S, self.took(self.arrive_when_ready))

    def took(self, callback):
        def marked(*args):
            self.worked = True
            callback(*args)
        return marked

    # --- the session -------------------------------------------------------------------------------------
    def on_env_info(self, msg):
        if not self.signer.takes(msg):
            return
        self.info = msg
        self.signer.start(msg)

    def on_env_state(self, msg):
        if self.presence is not None:
            self.presence.heard()
        self.env, self.env_at = msg, time.monotonic()
        if msg.phase == EnvState.FINISHED:
            self.end_session()

    def on_transition(self, msg):
        self.latest = {name: getattr(msg, name) for name in MOVE_FIELDS}

    def on_teacher_event(self, msg):
        if msg.kind == TeacherEvent.ARRIVE:
            self.present[msg.teacher_id] = msg.description
        else:
            self.present.pop(msg.teacher_id, None)

    def on_learner_status(self, msg):
        """Joined once the learner lists this teacher present: its ARRIVE and its Feedback travel on two topics
        with no order between them, and a key sent before the learner applied the ARRIVE would be refused."""
        if self.presence is None or self.session_over:
            return
        listed = any(t.teacher_id == self.teacher_id for t in msg.teachers)
        if listed != self.joined:
            self.joined = listed
            self.status = "" if listed else "reconnecting: the learner does not list this teacher present ..."

    def learner_listening(self):
        """The learner (the node publishing /mtaps/learner/status) hears our feedback, and we hear its status:
        a key sent now reaches it, and its status will say when it has our ARRIVE."""
        return (heard_by(self, self.feedback, topics.FEEDBACK.name, topics.STATUS.name)
                and self.learner_status.get_publisher_count() > 0)

    def arrive_when_ready(self):
        """ARRIVE at the env's current episode, once the map, the env's state and the learner are there and
        nobody else in the session has this id."""
        if self.presence is not None or self.session_over:
            return
        if self.info is None or self.env is None:
            self.status = "connecting: waiting for the env (/mtaps/env/info and /mtaps/env/state) ..."
            return
        if not self.learner_listening():
            self.status = "connecting: waiting for the learner to hear this teacher ..."
            return
        if self.teacher_id in self.present or self.count_publishers(qos.alive_topic(self.teacher_id)) > 0:
            raise already_teaching(self.teacher_id)
        self.ready_poll.cancel()
        self.presence = Presence(self, self.teacher_id)
        self.presence.signer = self.signer
        self.presence.on_deaf = self.leave_deaf
        self.presence.arrive(self.env.episode, 0, "human")
        self.status = "connecting: waiting for the learner to admit this teacher ..."

    def end_session(self):
        """The env announced the end: say so, send LEAVE (the learner merges this teacher) and stop."""
        if self.session_over:
            return
        self.session_over = True
        self.status = "THE SESSION IS OVER. Thank you for teaching! Your feedback was sent and kept."
        self.close()
        self.finished = True

    def leave_deaf(self):
        """Deaf after a stall, e.g. Ctrl-Z then fg (nodes/presence.py): say so, LEAVE and exit 1."""
        self.status = ("THIS TERMINAL STOPPED HEARING THE SESSION after it was suspended: leaving. "
                       "Start `mtaps teach` again to go on teaching.")
        self.finished, self.exit_code = True, 1

    def current_episode(self):
        """The episode a LEAVE now names: the current one, or after the end the one that never starts."""
        if self.env is not None:
            return self.env.episodes if self.env.phase == EnvState.FINISHED else self.env.episode
        return self.latest["episode"] if self.latest else 0

    def farewell(self):
        """The last line the person reads, under the last screen."""
        if self.presence is None:
            return "left before joining the session: nothing was sent"
        counts = self.counts
        ending = "the session is over" if self.session_over else "you left the session"
        return (f"{ending}: {counts[1]} positive, {counts[-1]} negative feedback sent ({counts['undone']} undone).\n"
                "LEAVE sent: the learner keeps what you taught.")

    def close(self):
        """The last feedback and study log entries delivered, then LEAVE, before the process exits: a LEAVE
        sent first could be merged before the feedback that preceded it."""
        if self.presence is not None:
            self.presence.leave(self.current_episode(), delivered_first=(self.feedback, self.key_log))
        else:
            self.key_log.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))

    # --- drawing -----------------------------------------------------------------------------------------
    def mark_drawn(self, now):
        """The newest Transition becomes a drawn move (what a press may be credited to) as it is drawn."""
        move = self.latest
        if move is None or (self.moves and self.moves[-1][0] is move):
            return
        if not self.moves or self.moves[-1][0]["episode"] != move["episode"]:
            self.trail = []
        self.trail.append(move["state"])
        self.moves.append((move, now))
        if move["done"] or move["truncated"]:
            how = ("the robot reached a GOAL (+1)" if move["done"] and move["reward"] > 0 else
                   "the robot fell into a HOLE (-1)" if move["done"] else "the robot ran out of moves")
            self.outcome = f">>> episode {move['episode']} is over: {how} <<<"
            self.outcome_until = now + OUTCOME_HOLD_S
        elif now >= self.outcome_until:
            self.outcome = ""

    def view(self, now):
        info, env, move = self.info, self.env, self.latest if self.moves else None
        view = terminal.View(teacher_id=self.teacher_id, counts=self.counts, last_key=self.last_key,
                             status=self.status, joined=self.joined)
        if info is not None:
            view.map_text, view.cols = info.map_text, max(info.cols, 1)
            view.agent = move["next_state"] if move else (env.state if env else info.start_state)
            view.move, view.trail = move, tuple(self.trail)
        if env is not None:
            view.episode, view.episodes, view.episode_reward = env.episode, env.episodes, env.episode_reward
            if env.step_period > 0 and env.phase == EnvState.RUNNING:
                view.countdown, view.step_period = env.step_period - (now - self.env_at), env.step_period
            elif env.phase == EnvState.PAUSED:
                view.pace_note = (PAUSED if not self.waiting_to_start() else READY_SENT if self.ready_sent
                                  else READY_WAIT)
        view.outcome = self.outcome if now < self.outcome_until or self.session_over else ""
        view.others = tuple(t if d == "human" else f"{t} (oracle)" for t, d in sorted(self.present.items())
                            if t != self.teacher_id)
        return view

    def screen(self, now, style=terminal.PLAIN):
        return terminal.render_view(self.view(now), KEY_HELP, style)

    # --- keys --------------------------------------------------------------------------------------------
    def on_key(self, key, now):
        if key in LEAVE_KEYS:
            self.log_key(key, now, KeyPress.LEAVE)
            self.finished = True
        elif key in VALUES:
            self.judge(key, VALUES[key], now)
        elif key in UNDO_KEYS:
            self.undo(key, now)
        elif key in READY_KEYS:
            self.say_ready(key, now)
        else:
            self.ignore(key, now, "not a key of this teacher (+ = - u r q)")

    def refusal(self):
        """Why no feedback can be sent now, or ''."""
        if self.session_over:
            return "the session is over"
        if not self.joined:
            return "not connected to the learner yet: nothing was sent"
        return ""

    def judge(self, key, value, now):
        """Feedback on the move this press is credited to (mtaps_ros/credit.py), among the drawn ones."""
        pressed = {(press.episode, press.step) for press in self.presses}
        judged = [i for i, (move, _) in enumerate(self.moves) if (move["episode"], move["step"]) in pressed]
        index = credited_index([drawn for _, drawn in self.moves], now, self.window, judged)
        why = self.refusal() or ("no move on screen yet" if index is None else "")
        if why:
            return self.ignore(key, now, why)
        move = self.moves[index][0]
        late = len(self.moves) - 1 - index
        msg = Feedback(teacher_id=self.teacher_id, episode=move["episode"], step=move["step"],
                       state=move["state"], action=min(int(move["action"]), 3), value=value, moves_late=late)
        self.send(msg)
        self.presses.append(msg)
        self.counts[value] += 1
        shown = self.moves[-1][0]
        judged = f"episode {move['episode']} step {move['step']}"
        self.last_key = (f"last key '{key}' at episode {shown['episode']} step {shown['step']}: {SIGN[value]} sent "
                         f"for {judged} ({terminal.ARROWS[msg.action]} {terminal.ACTION_NAMES[msg.action]})"
                         + (f", {late} move{'s' if late > 1 else ''} before the one on screen" if late else ""))
        self.log_key(key, now, KeyPress.FEEDBACK, sent=msg)

    def undo(self, key, now):
        """Take back the last press not yet undone: the same move with the opposite value, marked as a
        retraction, so the learner's F is exactly as before that press."""
        why = self.refusal() or ("nothing to undo" if not self.presses else "")
        if why:
            return self.ignore(key, now, why)
        press = self.presses.pop()
        msg = Feedback(teacher_id=self.teacher_id, episode=press.episode, step=press.step, state=press.state,
                       action=press.action, value=-press.value, moves_late=press.moves_late, retraction=True)
        self.send(msg)
        self.counts[press.value] -= 1
        self.counts["undone"] += 1
        self.last_key = f"last key '{key}': undid your {SIGN[press.value]} for episode {press.episode} step {press.step}"
        self.log_key(key, now, KeyPress.UNDO, sent=msg)

    def waiting_to_start(self):
        """The env is PAUSED at the session's first step: it waits for its people to be ready (start: ready)."""
        env = self.env
        return env is not None and env.phase == EnvState.PAUSED and (env.episode, env.step) == (0, 0)

    def say_ready(self, key, now):
        """READY to the env (PaceControl): a session with `start: ready` starts once every person said it."""
        why = (self.refusal() or ("the session is not waiting to start" if not self.waiting_to_start() else "")
               or ("you already said you are ready" if self.ready_sent else "")
               or ("the env does not hear this teacher yet: press r again"
                   if not heard_by(self, self.pace, topics.PACE.name, topics.ENV_STATE.name) else ""))
        if why:
            return self.ignore(key, now, why)
        msg = PaceControl(command=PaceControl.READY, sender=self.teacher_id)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pace.publish(msg)
        self.ready_sent = True
        self.last_key = f"last key '{key}': you said you are ready"
        self.log_key(key, now, KeyPress.READY)

    def ignore(self, key, now, reason):
        self.last_key = f"last key '{terminal.sanitise(key)}': ignored, {reason}"
        self.log_key(key, now, KeyPress.IGNORED, reason=reason)

    def send(self, msg):
        msg.header.stamp = self.get_clock().now().to_msg()
        self.feedback.publish(self.signer.sign("feedback", msg))

    def log_key(self, key, now, outcome, reason="", sent=None):
        """The study log entry of one key: when, what was on screen, and what it became."""
        msg = KeyPress(teacher_id=self.teacher_id, key=terminal.sanitise(key), code=ord(key), outcome=outcome,
                       reason=reason)
        if self.moves:
            shown, drawn = self.moves[-1]
            msg.shown, msg.shown_for = True, now - drawn
            msg.shown_episode, msg.shown_step, msg.shown_state = shown["episode"], shown["step"], shown["state"]
            msg.shown_action = min(int(shown["action"]), 3)
        if sent is not None:
            msg.value, msg.episode, msg.step = sent.value, sent.episode, sent.step
            msg.state, msg.action, msg.moves_late = sent.state, sent.action, sent.moves_late
        msg.header.stamp = self.get_clock().now().to_msg()
        self.key_log.publish(msg)


class Screen:
    """Frames to the terminal, written only when they change. A terminal that went away (window closed)
    is not an error: the teacher still sends LEAVE."""

    def __init__(self, stream, style):
        self.stream, self.style, self.shown, self.first = stream, style, None, True

    def show(self, lines):
        if lines == self.shown:
            return
        self.shown = lines
        try:
            self.stream.write(self.style.frame(lines, self.first))
            self.stream.flush()
        except OSError:
            pass
        self.first = False

    def say(self, text):
        try:
            print(text, file=self.stream, flush=True)
        except OSError:
            pass


def take_messages(executor, node):
    """Run the callbacks that are ready now (spin_once(0) takes one at a time)."""
    for _ in range(SPIN_BATCH):
        node.worked = False
        executor.spin_once(timeout_sec=0.0)
        if not node.worked:
            return


def pending_keys(fd, node, stop):
    """The keys typed meanwhile, up to a leave: a terminal that went away reads as 'q' for ever."""
    while not (node.finished or stop.requested) and (key := terminal.read_key(fd, 0.0)) is not None:
        yield key


def run_teacher(teacher_id=None, argv=None, key_file=None):
    """The terminal loop, in cbreak mode restored on every way out. Each turn: take the messages that came,
    handle the keys pressed meanwhile (against the screen they were pressed at), redraw, then wait for a key.
    So a key is always judged against moves already drawn."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    argv = list(sys.argv if argv is None else argv)
    runtime.parse_command_line("human_teacher", __doc__, PARAMS, argv)
    if not sys.stdin.isatty():
        print(f"human_teacher: {terminal.NOT_A_TERMINAL}", file=sys.stderr)
        return runtime.EXIT_BAD_INPUT
    dds_profile.apply()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = runtime.StopRequest()       # Ctrl-C still sends SIGINT in cbreak mode; SIGTERM likewise
    signal.signal(signal.SIGHUP, stop.request)      # the terminal window was closed: leave, as for q
    node, screen = None, None
    try:
        with terminal.cbreak(sys.stdin) as fd:
            style = terminal.Style(sys.stdout.fileno() if sys.stdout.isatty() else None)
            screen = Screen(sys.stdout, style)
            node = HumanTeacher(" ".join(runtime.params_files(argv)) or "parameters", teacher_id, key_file)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not node.finished and not stop.requested:
                take_messages(executor, node)
                for key in pending_keys(fd, node, stop):
                    node.on_key(key, time.monotonic())
                node.mark_drawn(time.monotonic())
                screen.show(node.screen(time.monotonic(), style))
                key = None if node.finished else terminal.read_key(fd, KEY_POLL_S)
                if key is not None:
                    node.on_key(key, time.monotonic())
            node.close()
            screen.show(node.screen(time.monotonic(), style))
    except runtime.BadInput as error:
        print(f"human_teacher: {error}", file=sys.stderr)
        return runtime.EXIT_BAD_INPUT
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
            if screen is not None:
                screen.say("\n" + node.farewell())
        rclpy.try_shutdown()
    return node.exit_code if node is not None else 0


def configure(parser):
    parser.add_argument("--id", required=True, help="your teacher id (letters, digits, '_'), e.g. alice")
    parser.add_argument("--key", metavar="FILE", help="your key file, from the session's operator (mtaps keys "
                                                      "create); without it your messages go unsigned, and only a "
                                                      "session with authentication off takes them")


def run(args):
    """`mtaps teach --id ID [--key FILE]`."""
    return run_teacher(args.id, ["human_teacher"], args.key)


def main(argv=None):
    return run_teacher(argv=argv)


if __name__ == "__main__":
    sys.exit(main())
