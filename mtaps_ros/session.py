"""Run a live session: env_node, learner_node and the config's oracle teachers as separate processes.

`mtaps session CONFIG [--record DIR]` reads CONFIG (a ROS params file, see docs/DESIGN.md), starts every
node with `--ros-args --params-file CONFIG`, runs `mtaps.episodes` episodes, stops the processes by pid
(teachers first, so their LEAVE is merged and saved) and prints the reward of each episode, the teachers
seen and the feedback counts. Human teachers join from other terminals with `mtaps teach --id NAME`.
With --record DIR the recorder node writes the session's bag to DIR."""
import json
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

EXE_DIR = Path(sys.prefix) / "lib" / "mtaps_ros"
EVENT_NAMES = {0: "ARRIVE", 1: "LEAVE", 2: "LOST"}
FEEDBACK_NAMES = {1: "positive", -1: "negative", 0: "abstain"}
STOP_TIMEOUT_S = 5.0
DISCOVERY_TIMEOUT_S = 20.0


def configure(parser):
    parser.add_argument("config", help="session config: a ROS params file (e.g. config/sessions/demo.yaml)")
    parser.add_argument("--record", metavar="DIR", help="also start the recorder, writing the bag to DIR")
    parser.add_argument("--json", metavar="FILE", help="write every transition, feedback, event and the final "
                                                      "learner status to FILE")
    parser.add_argument("--timeout", type=float, default=600.0, help="give up after this many seconds (600)")
    parser.add_argument("--logs", metavar="DIR", help="keep each node's output in DIR/<node>.log (default: a "
                                                      "temporary folder, kept only when the session fails)")


def node_commands(config_path, config, record_dir=None):
    """[(name, argv)] of the session's processes in start order: the recorder first so it misses nothing,
    the learner last, because it starts the first episode as soon as its teachers have arrived."""
    ros_args = ["--ros-args", "--params-file", str(config_path)]
    teachers = list(config.session_teachers)
    commands = []
    if record_dir:
        commands.append(("recorder", [EXE_DIR / "recorder", "--ros-args", "-p", f"output:={record_dir}"]))
    commands.append(("env_node", [EXE_DIR / "env_node", *ros_args, "-p", f"episodes:={config.episodes}"]))
    commands += [(teacher, [EXE_DIR / "oracle_teacher", *ros_args, "-r", f"__node:={teacher}"])
                 for teacher in teachers]
    wait = ["-p", f"wait_for_teachers:=[{', '.join(teachers)}]"] if teachers else []
    observers = 2 if record_dir else 1        # this session's observer, and the recorder
    commands.append(("learner_node", [EXE_DIR / "learner_node", *ros_args, *wait,
                                      "-p", f"wait_for_subscribers:={observers}"]))
    return commands


def stop_order(names):
    """Teachers first (their LEAVE reaches the learner, which merges and saves), then env, learner, recorder."""
    last = ("env_node", "learner_node", "recorder")
    return [n for n in names if n not in last] + [n for n in last if n in names]


@dataclass
class SessionLog:
    """What the session saw on the topics, and the summary made from it."""
    episodes: int
    transitions: list = field(default_factory=list)
    feedback: list = field(default_factory=list)
    events: list = field(default_factory=list)
    statuses: list = field(default_factory=list)
    final_transition_stamp: float = None
    last_status_stamp: float = None

    def add_transition(self, row, stamp):
        if any({k: t[k] for k in row} == row for t in self.transitions[-2:]):
            return              # the env's answer to a re-requested Action: the same Transition again
        self.transitions.append(dict(row, stamp=stamp))
        if row["episode"] == self.episodes - 1 and (row["done"] or row["truncated"]):
            self.final_transition_stamp = stamp

    def add_status(self, status, stamp):
        self.statuses.append(dict(status, stamp=stamp))
        self.last_status_stamp = stamp

    @property
    def status(self):
        """The learner's latest status (None before the first)."""
        return self.statuses[-1] if self.statuses else None

    @property
    def complete(self):
        """The last episode ended and the learner published its status after that (the two messages come
        from different processes, so they are ordered by their header stamps, not by arrival)."""
        return (self.final_transition_stamp is not None and self.last_status_stamp is not None
                and self.last_status_stamp >= self.final_transition_stamp)

    def rewards(self):
        """Total reward of each episode, in episode order."""
        totals = {}
        for row in self.transitions:
            totals[row["episode"]] = totals.get(row["episode"], 0.0) + row["reward"]
        return [totals[episode] for episode in sorted(totals)]

    def feedback_counts(self):
        """{teacher: {positive, negative, abstain}} over the session's episodes."""
        counts = {}
        for row in self.feedback:
            if row["episode"] < self.episodes:
                per_teacher = counts.setdefault(row["teacher_id"], dict.fromkeys(FEEDBACK_NAMES.values(), 0))
                per_teacher[FEEDBACK_NAMES.get(row["value"], "abstain")] += 1
        return counts

    def summary(self, seconds):
        steps_by_episode, teachers_by_episode = {}, {}
        for row in self.transitions:
            steps_by_episode[row["episode"]] = steps_by_episode.get(row["episode"], 0) + 1
            teachers_by_episode.setdefault(row["episode"], set()).update(row["feedback_from"])
        steps = len(self.transitions)
        stepping = self.transitions[-1]["stamp"] - self.transitions[0]["stamp"] if steps > 1 else 0.0
        lines = [f"{len(steps_by_episode)} episodes, {steps} steps in {seconds:.1f} s with start-up; "
                 f"stepping {(steps - 1) / max(stepping, 1e-9):.1f} steps/s", "",
                 "episode  steps  reward  teachers"]
        for episode, reward in zip(sorted(steps_by_episode), self.rewards()):
            lines.append(f"{episode:7d}  {steps_by_episode[episode]:5d}  {reward:6.1f}  "
                         f"{', '.join(sorted(teachers_by_episode[episode])) or '-'}")
        lines += ["", "teachers seen:"]
        for event in self.events:
            extra = f", leaves at {event['leave_episode']}" if event["kind"] == "ARRIVE" and event["leave_episode"] else ""
            lines.append(f"  {event['teacher_id']}: {event['kind']} at episode {event['episode']}{extra}")
        counts_by_teacher = sorted(self.feedback_counts().items())
        width = max([len("teacher")] + [len(teacher) for teacher, _ in counts_by_teacher])
        lines += ["", "feedback:", f"  {'teacher':<{width}}  positive  negative  abstain"]
        for teacher, counts in counts_by_teacher:
            lines.append(f"  {teacher:<{width}}  {counts['positive']:8d}  {counts['negative']:8d}  "
                         f"{counts['abstain']:7d}")
        if self.status and self.status["merged_teacher_ids"]:
            weights = ", ".join(f"{t} {w:+.3f}" for t, w in zip(self.status["merged_teacher_ids"],
                                                                self.status["merged_weights"]))
            lines += ["", f"merged (w_n): {weights}"]
        return "\n".join(lines)

    def to_json(self):
        return {"episodes": self.episodes, "rewards": self.rewards(), "transitions": self.transitions,
                "feedback": self.feedback, "events": self.events, "statuses": self.statuses,
                "feedback_counts": self.feedback_counts()}


def message_dict(msg, fields):
    return {name: (list(getattr(msg, name)) if isinstance(getattr(msg, name), (list, tuple)) or
                   hasattr(getattr(msg, name), "tolist") else getattr(msg, name)) for name in fields}


def status_dict(msg):
    row = message_dict(msg, ("episode", "num_states", "num_actions", "global_q", "global_f",
                             "merged_teacher_ids", "merged_weights", "rejected_feedback",
                             "rejected_transitions", "rejected_events"))
    row["teachers"] = [{"teacher_id": t.teacher_id, "q": list(t.q), "f": list(t.f),
                        "feedback_count": t.feedback_count} for t in msg.teachers]
    return row


def make_observer(log, context=None):
    """An rclpy node that fills `log` from the session's topics."""
    from rclpy.node import Node
    from mtaps_interfaces.msg import Feedback, LearnerStatus, TeacherEvent, Transition
    from mtaps_ros.nodes import qos
    from mtaps_ros.nodes.convert import stamp_seconds

    node = Node("mtaps_session", context=context)
    qos.subscription(node, Transition, "transition", lambda m: log.add_transition(message_dict(
        m, ("episode", "step", "state", "action", "reward", "next_state", "done", "truncated", "feedback_from")),
        stamp_seconds(m.header.stamp)))
    qos.subscription(node, Feedback, "feedback", lambda m: log.feedback.append(message_dict(
        m, ("teacher_id", "episode", "step", "state", "action", "value"))))

    def on_event(msg):
        row = message_dict(msg, ("teacher_id", "episode", "leave_episode", "description"))
        log.events.append(dict(row, kind=EVENT_NAMES.get(msg.kind, str(msg.kind)),
                               stamp=stamp_seconds(msg.header.stamp)))
    qos.subscription(node, TeacherEvent, "teacher_events", on_event)
    qos.subscription(node, LearnerStatus, "status",
                     lambda m: log.add_status(status_dict(m), stamp_seconds(m.header.stamp)))
    return node


class Children:
    """The session's processes, each logging to its own file, stopped by pid."""

    def __init__(self, log_dir):
        self.log_dir = Path(log_dir)
        self.procs = {}

    def start(self, name, argv):
        log = open(self.log_dir / f"{name}.log", "w")
        self.procs[name] = subprocess.Popen([str(a) for a in argv], stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)

    def failed(self):
        """(name, exit code) of a process that ended with an error, else None (a teacher's exit 0 is a LEAVE,
        the env's and the learner's the end of the session)."""
        for name, proc in self.procs.items():
            code = proc.poll()
            if code not in (None, 0) or (code == 0 and name == "recorder"):
                return name, code
        return None

    def ended(self, name):
        return name in self.procs and self.procs[name].poll() is not None

    def stop_all(self):
        for name in stop_order(list(self.procs)):
            proc = self.procs[name]
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()

    def tail(self, name, lines=15):
        return "\n".join((self.log_dir / f"{name}.log").read_text(errors="replace").splitlines()[-lines:])


def discovered(observer, config):
    """The observer sees the env's and every teacher's publishers. Until then it would miss their first
    messages (a participant discovers one started after it only at its next announcement: see
    mtaps_ros/nodes/__init__.py), so the learner, which starts the steps, is started after this, and waits
    itself until its status has the observer (and recorder) as subscribers."""
    return (observer.count_publishers("/mtaps/transition") >= 1
            and observer.count_publishers("/mtaps/feedback") >= len(config.session_teachers))


def spin_until(executor, predicate, timeout):
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def stop_on_sigterm(signum, frame):
    raise KeyboardInterrupt


def run(args):
    import mtaps_ros.nodes  # noqa: F401  (before rclpy: the DDS set-up of every mtaps process)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from mtaps_ros.core.config import ConfigError, load_config
    try:
        config = load_config(args.config)
    except ConfigError as error:
        print(f"mtaps session: {error}", file=sys.stderr)
        return 2
    log = SessionLog(config.episodes)
    log_dir = args.logs or tempfile.mkdtemp(prefix="mtaps-session-")
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    children = Children(log_dir)
    # Our handlers, not rclpy's: rclpy's would shut the context down under the final spin below.
    signal.signal(signal.SIGTERM, stop_on_sigterm)     # a killed session still stops its nodes by pid
    signal.signal(signal.SIGINT, signal.default_int_handler)   # also when started with SIGINT ignored
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    observer = make_observer(log)
    executor = SingleThreadedExecutor()
    executor.add_node(observer)
    started = time.monotonic()
    problem = None
    try:
        for name, argv in node_commands(Path(args.config).resolve(), config, args.record):
            if name == "learner_node" and not spin_until(
                    executor, lambda: discovered(observer, config) or children.failed(), DISCOVERY_TIMEOUT_S):
                problem = f"the env and teacher nodes were not discovered within {DISCOVERY_TIMEOUT_S:.0f} s"
                break
            children.start(name, argv)
            if name == "recorder" and not spin_until(
                    executor, lambda: observer.count_subscribers("/mtaps/transition") >= 2 or children.failed(),
                    DISCOVERY_TIMEOUT_S):
                problem = f"the recorder did not subscribe within {DISCOVERY_TIMEOUT_S:.0f} s"
                break
        if problem is None:
            spin_until(executor, lambda: log.complete or children.failed() or children.ended("learner_node"),
                       args.timeout)
            spin_until(executor, lambda: log.complete, 1.0 if children.ended("learner_node") else 0.0)
            failed = children.failed()
            if failed:
                problem = f"{failed[0]} exited with code {failed[1]}:\n{children.tail(failed[0])}"
            elif not log.complete:
                problem = f"the session did not finish {config.episodes} episodes within {args.timeout:.0f} s"
        seconds = time.monotonic() - started
    except KeyboardInterrupt:
        problem, seconds = "interrupted", time.monotonic() - started
    finally:
        children.stop_all()
        spin_until(executor, lambda: False, 0.2)        # the teachers' LEAVE and last status
        observer.destroy_node()
        rclpy.try_shutdown()
    print(f"session {args.config}: " + log.summary(seconds))
    if args.json:
        Path(args.json).write_text(json.dumps(log.to_json()) + "\n")
    if problem:
        print(f"mtaps session: {problem}\nnode logs: {log_dir}", file=sys.stderr)
        return 1
    if not args.logs:
        shutil.rmtree(log_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    import argparse
    session_parser = argparse.ArgumentParser(prog="python -m mtaps_ros.session", description=__doc__)
    configure(session_parser)
    sys.exit(run(session_parser.parse_args()))
