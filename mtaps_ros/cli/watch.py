"""Watch a live session from the experimenter's terminal: `mtaps watch` (any session on this ROS_DOMAIN_ID),
and what `mtaps session` prints while a paced session runs.

Every few seconds one line: the episode and step, the measured pace, the episode's reward, and each
connected teacher with its feedback counts (positive, negative, undone); the learner's rejected messages.
As they happen: teachers joining, leaving or lost, the session paused, started or resumed (`mtaps pace`),
and warnings (input the learner rejected, a stalled env, presses credited to an earlier move than the one
on screen). Ends at the env's FINISHED, or Ctrl-C."""
import sys
import time
from collections import deque
from dataclasses import dataclass, field

EVENT_NAMES = {0: "ARRIVE", 1: "LEAVE", 2: "LOST"}
PHASES = {0: "running", 1: "paused", 2: "finished"}
PACE_WINDOW_S = 5.0          # the pace is measured over the steps of the last few seconds
STALL_PERIODS = 4            # no step for this many step periods: a warning
DEFAULT_PERIOD_S = 2.0


@dataclass
class TeacherCounts:
    kind: str = "?"
    positive: int = 0
    negative: int = 0
    undone: int = 0
    late: int = 0            # presses credited to an earlier move than the one on screen
    present: bool = True

    def text(self):
        late = f", {self.late} late" if self.late else ""
        return f"+{self.positive} -{self.negative} undone {self.undone}{late}"


@dataclass
class Progress:
    """What the experimenter sees, from the session's messages (plain values in, lines of text out)."""
    started: float = field(default_factory=time.monotonic)
    state: dict = None                          # the latest EnvState, as a dict
    steps: deque = field(default_factory=lambda: deque(maxlen=200))    # monotonic times of steps
    teachers: dict = field(default_factory=dict)   # id -> TeacherCounts
    rejected: tuple = (0, 0, 0)
    pending: list = field(default_factory=list)    # lines to print as they happen
    stall_warned: bool = False
    moved_at: float = None                         # the last step or change of phase (a pause is no stall)

    def stamp(self, now):
        return f"[{now - self.started:7.1f} s]"

    def on_state(self, state, now):
        previous = self.state
        self.state = state
        if previous is None or (previous["episode"], previous["step"]) != (state["episode"], state["step"]):
            self.steps.append(now)
        if previous is None or (previous["episode"], previous["step"], previous["phase"]) != (
                state["episode"], state["step"], state["phase"]):
            self.moved_at, self.stall_warned = now, False
        if state["phase"] == 2 and (previous is None or previous["phase"] != 2):
            self.pending.append(f"{self.stamp(now)} the session is over (episode {state['episode']})")
        elif previous is not None and previous["phase"] != state["phase"]:
            self.pending.append(f"{self.stamp(now)} the session is {PHASES.get(state['phase'], '?')} at episode "
                                f"{state['episode']} step {state['step']}")
        elif previous is None and state["phase"] == 1:
            self.pending.append(f"{self.stamp(now)} the session is paused: `mtaps pace start` (or every person "
                                "pressing r) starts it, `mtaps pace resume` resumes it")

    def on_event(self, event, now):
        kind = EVENT_NAMES.get(event["kind"], str(event["kind"]))
        counts = self.teachers.setdefault(event["teacher_id"], TeacherCounts())
        if kind == "ARRIVE":
            counts.kind, counts.present = ("human" if event["description"] == "human" else "oracle"), True
            self.pending.append(f"{self.stamp(now)} {event['teacher_id']} ({counts.kind}) joined at episode "
                                f"{event['episode']}")
        else:
            counts.present = False
            what = "left" if kind == "LEAVE" else "was LOST (no LEAVE: liveliness lapsed)"
            self.pending.append(f"{self.stamp(now)} {event['teacher_id']} {what} at episode {event['episode']}")
            if kind == "LOST":
                self.pending.append(f"{self.stamp(now)} warning: {event['teacher_id']} was lost")

    def on_feedback(self, feedback, now):
        counts = self.teachers.setdefault(feedback["teacher_id"], TeacherCounts())
        value = feedback["value"]
        if feedback.get("retraction"):
            counts.undone += 1
            if value > 0:
                counts.negative -= 1
            elif value < 0:
                counts.positive -= 1
            return
        counts.positive += value > 0
        counts.negative += value < 0
        if feedback.get("moves_late", 0) > 0:
            counts.late += 1

    def on_status(self, rejected, now):
        if rejected != self.rejected and any(new > old for new, old in zip(rejected, self.rejected)):
            self.pending.append(f"{self.stamp(now)} warning: the learner rejected input: feedback {rejected[0]}, "
                                f"transitions {rejected[1]}, events {rejected[2]} so far")
        self.rejected = rejected

    def pace(self, now):
        recent = [t for t in self.steps if now - t <= PACE_WINDOW_S]
        return (len(recent) - 1) / (recent[-1] - recent[0]) if len(recent) > 1 and recent[-1] > recent[0] else 0.0

    def check_stall(self, now):
        state = self.state
        if (state and state["phase"] == 0 and state["step_period"] > 0 and not self.stall_warned
                and now - self.moved_at > STALL_PERIODS * state["step_period"]):
            self.stall_warned = True
            self.pending.append(f"{self.stamp(now)} warning: no step for {now - self.moved_at:.1f} s "
                                f"(a move every {state['step_period']:.1f} s expected): is the learner running?")

    def line(self, now):
        state = self.state
        if state is None:
            where = "waiting for the env (/mtaps/env/state)"
        else:
            where = (f"episode {state['episode']}/{state['episodes']} step {state['step']} "
                     f"{PHASES.get(state['phase'], '?')}, {self.pace(now):.1f} steps/s, "
                     f"episode reward {state['episode_reward']:+.1f}")
        present = [f"{t} ({c.kind}) {c.text()}" for t, c in sorted(self.teachers.items()) if c.present]
        teachers = "; ".join(present) or "no teacher"
        rejected = sum(self.rejected)
        return f"{self.stamp(now)} {where} | {teachers} | rejected {rejected}"

    def take_lines(self, now):
        """The lines that happened since the last call, then the progress line."""
        self.check_stall(now)
        lines, self.pending = self.pending, []
        return lines + [self.line(now)]


def add_to(executor, out=None, period=DEFAULT_PERIOD_S, context=None):
    """Watch the session from `executor`'s own spinning: a node that feeds a Progress and prints its lines
    to `out` (stderr by default) every `period` seconds. Returns (the Progress, the node)."""
    from rclpy.node import Node
    from mtaps_interfaces.msg import EnvState, Feedback, LearnerStatus, TeacherEvent
    from mtaps_ros.nodes import qos

    out = out or sys.stderr
    progress = Progress()
    node = Node("mtaps_monitor", context=context)
    now = time.monotonic
    qos.subscription(node, EnvState, "env_state", lambda m: progress.on_state(
        {name: getattr(m, name) for name in ("phase", "episode", "step", "episodes", "episode_reward",
                                             "step_period")}, now()))
    qos.subscription(node, TeacherEvent, "teacher_events", lambda m: progress.on_event(
        {"teacher_id": m.teacher_id, "kind": m.kind, "episode": m.episode, "description": m.description}, now()))
    qos.subscription(node, Feedback, "feedback", lambda m: progress.on_feedback(
        {"teacher_id": m.teacher_id, "value": m.value, "retraction": m.retraction, "moves_late": m.moves_late},
        now()))
    qos.subscription(node, LearnerStatus, "status", lambda m: progress.on_status(
        (m.rejected_feedback, m.rejected_transitions, m.rejected_events), now()))

    def show():
        print("\n".join(progress.take_lines(now())), file=out, flush=True)
    node.create_timer(period, show)
    executor.add_node(node)
    return progress, node


def watch_paced(executor, config):
    """`mtaps session`'s hook: progress on stderr while a paced session runs (a lockstep one takes seconds)."""
    if config.env["mode"] == "paced":
        add_to(executor)


def configure(parser):
    parser.add_argument("--period", type=float, default=DEFAULT_PERIOD_S,
                        help=f"seconds between progress lines ({DEFAULT_PERIOD_S:g})")


def run(args):
    """`mtaps watch`: print the session's progress until it is over or Ctrl-C."""
    if not args.period > 0:
        print(f"mtaps watch: --period {args.period}: give a positive number of seconds", file=sys.stderr)
        return 2
    from mtaps_ros.nodes import dds_profile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtaps_ros.nodes.runtime import StopRequest
    dds_profile.apply()
    rclpy.init(args=[])
    stop = StopRequest()
    executor = SingleThreadedExecutor()
    progress, node = add_to(executor, sys.stdout, args.period)
    try:
        while not stop.requested and not (progress.state and progress.state["phase"] == 2):
            executor.spin_once(timeout_sec=0.1)
        print("\n".join(progress.take_lines(time.monotonic())), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
