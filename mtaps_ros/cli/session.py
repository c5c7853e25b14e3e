"""Run a live session: env_node, learner_node and the config's oracle teachers as separate processes.

`mtaps session CONFIG [--record DIR]` reads CONFIG (a ROS params file, see docs/DESIGN.md), starts every
node with `--ros-args --params-file CONFIG`, runs `mtaps.episodes` episodes, stops the processes by pid
(teachers first, so their LEAVE is merged and saved) and prints the reward of each episode, the teachers
seen and the feedback counts. Human teachers join from other terminals with `mtaps teach --id NAME`.
With --record DIR the recorder node writes the session's bag to DIR. Teacher messages are authenticated
(mtaps_ros/session_auth.py): the session makes its oracles' keys, in a temporary keystore unless
--keystore DIR is given."""
import json
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from mtaps_ros import processes
from mtaps_ros.core.gridworld import BatchedGrid, MapError, map_contradiction
from mtaps_ros.cli.watch import watch_paced
from mtaps_ros.protocol import FEEDBACK_NAMES
from mtaps_ros.nodes.runtime import StopRequest, shown
from mtaps_ros.session_auth import SessionAuthError, session_auth

EXE_DIR = Path(sys.prefix) / "lib" / "mtaps_ros"
STOP_TIMEOUT_S = 5.0
# At the session's end the teachers leave on the env's FINISHED; only those still running after this are stopped.
TEACHERS_LEAVE_S = 5.0
DISCOVERY_TIMEOUT_S = 20.0
# The session loop's rest after each wake-up (spin_until): the observer then takes what queued meanwhile at once.
OBSERVER_REST_S = 0.02
ID_SHOWN = 40       # characters of a teacher id (which comes from a message) in the summary


def shown_id(teacher_id):
    return shown(teacher_id, ID_SHOWN, 3 * ID_SHOWN)


def configure(parser):
    parser.add_argument("config", help="session config: a ROS params file (e.g. config/sessions/demo.yaml)")
    parser.add_argument("--record", metavar="DIR", help="also start the recorder, writing the bag to DIR")
    parser.add_argument("--json", metavar="FILE", help="write every transition, feedback, event and the final "
                                                      "learner status to FILE")
    parser.add_argument("--timeout", type=float, default=600.0, help="give up after this many seconds (600)")
    parser.add_argument("--logs", metavar="DIR", help="keep each node's output in DIR/<node>.log (default: a "
                                                      "temporary folder, kept only when the session fails)")
    parser.add_argument("--keystore", metavar="DIR", help="the teachers' keys: a key is made here for every oracle "
                                                          "and person without one (default: a temporary keystore)")


def recorder_command(record_dir):
    return "recorder", [EXE_DIR / "recorder", "--ros-args", "-p", f"output:={record_dir}"]


def node_override(node, name, value):
    """`-p NODE:NAME:=VALUE`. rcl lets a params file's node section win over a plain `-p NAME:=VALUE`, which
    applies to every node: the session's own values must name the node, or a config setting the same key
    silently replaces them (a config's wait_for_subscribers did, and the learner started without the observer)."""
    return ["-p", f"{node}:{name}:={value}"]


def learner_command(config_path, config, teachers, recording, auth=None):
    """The learner waits for the ARRIVE of `teachers` and for its status subscribers: the config's own
    (learner_node.wait_for_subscribers, e.g. an experimenter's monitor), this session's observer, and the
    recorder when `recording`."""
    wait = node_override("learner_node", "wait_for_teachers", f"[{', '.join(teachers)}]") if teachers else []
    subscribers = config.learner_node["wait_for_subscribers"] + (2 if recording else 1)
    return "learner_node", [EXE_DIR / "learner_node", "--ros-args", "--params-file", str(config_path), *wait,
                            *node_override("learner_node", "wait_for_subscribers", subscribers),
                            *(auth.node_args() if auth else [])]


def node_commands(config_path, config, record_dir=None, auth=None):
    """[(name, argv)] of the session's processes in start order: the recorder first so it misses nothing,
    the learner last, because it starts the first episode as soon as its teachers have arrived."""
    ros_args = ["--ros-args", "--params-file", str(config_path)]
    commands = [recorder_command(record_dir)] if record_dir else []
    commands.append(("env_node", [EXE_DIR / "env_node", *ros_args,
                                  *node_override("env_node", "episodes", config.episodes),
                                  *(auth.node_args() if auth else [])]))
    commands += [(teacher, [EXE_DIR / "oracle_teacher", *ros_args, "-r", f"__node:={teacher}",
                            *(auth.teacher_args(teacher) if auth else [])])
                 for teacher in config.session_teachers]
    commands.append(learner_command(config_path, config, list(config.session_teachers), bool(record_dir), auth))
    return commands


NON_TEACHERS = ("env_node", "learner_node", "recorder")


def teacher_names(names):
    return [n for n in names if n not in NON_TEACHERS]


def stop_order(names):
    """Teachers first (their LEAVE reaches the learner, which merges and saves), then env, learner, recorder."""
    return teacher_names(names) + [n for n in NON_TEACHERS if n in names]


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
    teachers: set = field(default_factory=set)      # the ids whose feedback the log keeps: the session's own
    ignored_feedback: int = 0                       # and those that ARRIVEd; the rest is only counted
    world: tuple = None                             # (BatchedGrid, max_moves): Transitions the map contradicts
    contradicted_transitions: int = 0               # (a rogue's) are counted, not believed; None: all believed

    def keeps_feedback_of(self, teacher_id):
        return teacher_id in self.teachers

    def ignore_feedback(self, _teacher_id):
        self.ignored_feedback += 1

    def add_transition(self, row, stamp):
        if self.world is not None and map_contradiction(
                self.world[0], row["step"], self.world[1], row["state"], row["action"], row["next_state"],
                row["reward"], row["done"], row["truncated"]):
            self.contradicted_transitions += 1
            return
        if any({k: t[k] for k in row} == row for t in self.transitions[-2:]):
            return              # the env's answer to a re-requested Action: the same Transition again
        self.transitions.append(dict(row, stamp=stamp))
        if row["episode"] == self.episodes - 1 and (row["done"] or row["truncated"]):
            self.final_transition_stamp = stamp

    def add_status(self, status, stamp):
        self.statuses.append(dict(status, stamp=stamp))
        self.last_status_stamp = stamp

    @property
    def episode(self):
        """The episode of the last Transition seen (0 before the first)."""
        return self.transitions[-1]["episode"] if self.transitions else 0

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
        """{teacher: {positive, negative, abstain, undone}} over the session's episodes; an undo (a retraction)
        takes its press back out of its sign's count and is counted as undone, not as one more feedback."""
        counts = {}
        for row in self.feedback:
            if row["episode"] < self.episodes:
                per_teacher = counts.setdefault(row["teacher_id"],
                                                dict.fromkeys([*FEEDBACK_NAMES.values(), "undone"], 0))
                if row.get("retraction") and row["value"] in (-1, 1):
                    per_teacher[FEEDBACK_NAMES[-row["value"]]] -= 1
                    per_teacher["undone"] += 1
                else:
                    per_teacher[FEEDBACK_NAMES.get(row["value"], "abstain")] += 1
        return counts

    def summary(self, seconds):
        steps_by_episode, teachers_by_episode = {}, {}
        for row in self.transitions:
            steps_by_episode[row["episode"]] = steps_by_episode.get(row["episode"], 0) + 1
            teachers_by_episode.setdefault(row["episode"], set()).update(row["feedback_from"])
        for row in self.feedback:       # a person's feedback comes after the step, so feedback_from lacks it
            if row["value"] != 0 and row["episode"] in teachers_by_episode:
                teachers_by_episode[row["episode"]].add(row["teacher_id"])
        steps = len(self.transitions)
        stepping = self.transitions[-1]["stamp"] - self.transitions[0]["stamp"] if steps > 1 else 0.0
        lines = [f"{len(steps_by_episode)} episodes, {steps} steps in {seconds:.1f} s with start-up; "
                 f"stepping {(steps - 1) / max(stepping, 1e-9):.1f} steps/s", "",
                 "episode  steps  reward  teachers"]
        for episode, reward in zip(sorted(steps_by_episode), self.rewards()):
            lines.append(f"{episode:7d}  {steps_by_episode[episode]:5d}  {reward:6.1f}  "
                         f"{', '.join(map(shown_id, sorted(teachers_by_episode[episode]))) or '-'}")
        lines += ["", "teachers seen:"]
        for event in self.events:
            extra = f", leaves at {event['leave_episode']}" if event["kind"] == "ARRIVE" and event["leave_episode"] else ""
            lines.append(f"  {shown_id(event['teacher_id'])}: {event['kind']} at episode {event['episode']}{extra}")
        counts_by_teacher = [(shown_id(teacher), counts) for teacher, counts in sorted(self.feedback_counts().items())]
        width = max([len("teacher")] + [len(teacher) for teacher, _ in counts_by_teacher])
        lines += ["", "feedback:", f"  {'teacher':<{width}}  positive  negative  abstain  undone"]
        for teacher, counts in counts_by_teacher:
            lines.append(f"  {teacher:<{width}}  {counts['positive']:8d}  {counts['negative']:8d}  "
                         f"{counts['abstain']:7d}  {counts['undone']:6d}")
        if self.ignored_feedback:
            lines.append(f"  ({self.ignored_feedback} feedback messages from ids that never arrived: not counted)")
        if self.contradicted_transitions:
            lines.append(f"  ({self.contradicted_transitions} Transitions that the map contradicts: not counted)")
        if self.status and self.status["merged_teacher_ids"]:
            weights = ", ".join(f"{shown_id(t)} {w:+.3f}" for t, w in zip(self.status["merged_teacher_ids"],
                                                                self.status["merged_weights"]))
            lines += ["", f"merged (w_n): {weights}"]
        return "\n".join(lines)

    def to_json(self):
        return {"episodes": self.episodes, "rewards": self.rewards(), "transitions": self.transitions,
                "feedback": self.feedback, "events": self.events, "statuses": self.statuses,
                "feedback_counts": self.feedback_counts(), "ignored_feedback": self.ignored_feedback,
                "contradicted_transitions": self.contradicted_transitions}


class Children:
    """The session's processes, each logging to its own file (a restart appends to it), stopped by pid."""

    def __init__(self, log_dir):
        self.log_dir = Path(log_dir)
        self.procs = {}
        self.commands = {}
        self.reported = set()       # processes whose end was already handed out by ended()

    def start(self, name, argv):
        self.commands[name] = argv
        self.reported.discard(name)
        self.procs[name] = processes.start(argv, self.log_dir / f"{name}.log", mode="a")

    def running(self, name):
        return name in self.procs and self.procs[name].poll() is None

    def failed(self):
        """(name, exit code) of a process that ended with an error, else None (a teacher's exit 0 is a LEAVE,
        the env's and the learner's the end of the session)."""
        for name, proc in self.procs.items():
            code = proc.poll()
            if code not in (None, 0) or (code == 0 and name == "recorder"):
                return name, code
        return None

    def ended(self):
        """[(name, exit code)] of the processes that ended since the last call."""
        done = [(name, proc.poll()) for name, proc in self.procs.items()
                if name not in self.reported and proc.poll() is not None]
        self.reported.update(name for name, _ in done)
        return done

    def stop_all(self):
        for name in stop_order(list(self.procs)):
            processes.stop(self.procs[name], signal.SIGINT, STOP_TIMEOUT_S)

    def tail(self, name, lines=15):
        return "\n".join((self.log_dir / f"{name}.log").read_text(errors="replace").splitlines()[-lines:])


def exit_text(code):
    return f"killed by signal {-code}" if code < 0 else f"exit code {code}"


class Supervisor:
    """What `mtaps session` does when one of its nodes ends while the session runs, as launch does with
    respawn, so that one dead process costs at most what it held:
    - a teacher that dies (any end but exit 0, its LEAVE) goes down the learner's LOST path and the session
      goes on; should the learner not declare it LOST within LOST_FALLBACK_S (its heartbeat was never
      matched), the session sends the LEAVE the teacher could not send;
    - a dead recorder is reported and restarted into the next bag part (DIR_part1, ...); the dead part is
      repaired at the end; on a full disk, or when it cannot open its bag, recording stops and the session
      goes on;
    - a dead env or learner is restarted once (the learner waiting only for the teachers still running) and
      must resume the session, a Transition at the episode it reached, within RESUME_TIMEOUT_S; otherwise the
      session stops with `problem` set, and the usual stop saves what the learner holds."""

    RESUME_TIMEOUT_S = 15.0
    RECORDER_RESTARTS = 3
    MIN_FREE_BYTES = 1 << 20        # below this the recorder's disk counts as full
    FINISH_GRACE_S = 5.0            # an env or learner that ended by itself: time for the session's last status
    LOST_FALLBACK_S = 3.0

    def __init__(self, children, log, config_path, config, record_dir=None, send_leave=None, auth=None):
        self.children, self.log, self.config, self.send_leave, self.auth = children, log, config, send_leave, auth
        self.dead_teachers = {}     # teacher id -> (events seen at its death, when the session sends its LEAVE)
        self.config_path, self.record_dir = config_path, record_dir
        self.notes = []             # one line per thing that happened, printed as it happens
        self.problem = None         # why the session must stop, once it must
        self.restarted = set()
        self.resuming = None        # (name, episode, transitions seen before, restart wall time, deadline)
        self.bag_parts = [record_dir] if record_dir else []
        self.dead_parts = []
        self.finish_deadline = None
        self.learner_finished = False   # the learner exited 0: it does so only at the session's end, saved

    def note(self, text):
        self.notes.append(text)
        print(f"mtaps session: {text}", file=sys.stderr, flush=True)

    def must_stop(self):
        """Handle every process that ended since the last call; True once the session has to stop."""
        for name, code in self.children.ended():
            if name == "recorder":
                self.recorder_ended(code)
            elif name in ("env_node", "learner_node"):
                self.stepper_ended(name, code)
            elif code != 0:
                self.note(f"teacher {name} died ({exit_text(code)}): the learner declares it LOST, the session "
                          "goes on")
                self.dead_teachers[name] = (len(self.log.events), time.monotonic() + self.LOST_FALLBACK_S)
        self.check_lost()
        self.check_resumed()
        if self.learner_finished:
            return True
        if self.finish_deadline is not None and time.monotonic() > self.finish_deadline and not self.log.complete:
            self.problem = self.problem or "a node ended before the session's last episode"
        return self.problem is not None

    def recorder_ended(self, code):
        bag = self.bag_parts[-1]
        self.dead_parts.append(bag)
        free = shutil.disk_usage(Path(bag).resolve().parent).free
        last_line = self.children.tail("recorder", 1)
        if free < self.MIN_FREE_BYTES:
            self.note(f"recording stopped: the disk of {bag} is full ({free} bytes free); the session goes on")
        elif code == 2 or len(self.bag_parts) > self.RECORDER_RESTARTS:
            self.note(f"recording stopped: the recorder of {bag} ended ({exit_text(code)}): {last_line}")
        else:
            part = f"{self.record_dir}_part{len(self.bag_parts)}"
            self.bag_parts.append(part)
            self.children.start(*recorder_command(part))
            self.note(f"the recorder of {bag} died ({exit_text(code)}): recording goes on into {part}")

    def stepper_ended(self, name, code):
        if code == 0 and name == "learner_node":
            # The learner ends the session itself (FINISHED: merged, saved, its last status published). The
            # log's own test can be kept open by a rogue's Transitions, which the log cannot tell from the env's.
            self.learner_finished = True
            return
        if code == 0:
            self.finish_deadline = time.monotonic() + self.FINISH_GRACE_S
            return
        if name in self.restarted:
            self.problem = f"{name} died again ({exit_text(code)}) after its restart: the session stops"
            return
        self.restarted.add(name)
        episode = self.log.episode
        argv = self.children.commands[name]
        if name == "learner_node":
            teachers = [t for t in self.config.session_teachers if self.children.running(t)]
            argv = learner_command(self.config_path, self.config, teachers, bool(self.bag_parts), self.auth)[1]
        self.children.start(name, argv)
        self.resuming = (name, episode, len(self.log.transitions), time.time(),
                         time.monotonic() + self.RESUME_TIMEOUT_S)
        self.note(f"{name} died ({exit_text(code)}) at episode {episode}: restarted once to resume from the "
                  "saved state")

    def check_lost(self):
        for teacher_id, (seen, deadline) in list(self.dead_teachers.items()):
            if any(e["teacher_id"] == teacher_id and e["kind"] != "ARRIVE" for e in self.log.events[seen:]):
                del self.dead_teachers[teacher_id]
            elif time.monotonic() > deadline and self.send_leave:
                del self.dead_teachers[teacher_id]
                episode = self.log.episode
                self.send_leave(teacher_id, episode)
                self.note(f"the learner did not declare {teacher_id} lost within {self.LOST_FALLBACK_S:.0f} s: "
                          f"the session sent its LEAVE at episode {episode}")

    def check_resumed(self):
        if self.resuming is None:
            return
        name, episode, seen, restarted_at, deadline = self.resuming
        # stamped after the restart: the dead process's last Transitions can still be on their way to the log
        if any(row["episode"] >= episode and row["stamp"] > restarted_at for row in self.log.transitions[seen:]):
            self.resuming = None
            self.note(f"{name} restarted: the session resumed at episode {episode}")
        elif time.monotonic() > deadline:
            self.problem = (f"{name} was restarted but the session did not resume at episode {episode} within "
                            f"{self.RESUME_TIMEOUT_S:.0f} s: stopping, with what the learner holds saved")

    def repair_dead_parts(self):
        """Close the bag parts of recorders that died: `mtaps recover` on each."""
        from mtaps_ros.bag.reader import BagReadError
        from mtaps_ros.bag.recover import recover
        for bag in self.dead_parts:
            try:
                self.note(recover(bag).report().splitlines()[0])
            except (BagReadError, OSError) as error:
                self.note(f"{bag}: not repaired ({error}); run `mtaps recover {bag}` once there is room")


def discovered(observer, config):
    """The observer sees the env's and every teacher's publishers. Until then it would miss their first
    messages (a participant discovers one started after it only at its next announcement: see
    mtaps_ros/nodes/__init__.py), so the learner, which starts the steps, is started after this, and waits
    itself until its status has the observer (and recorder) as subscribers."""
    return (observer.count_publishers("/mtaps/transition") >= 1
            and observer.count_publishers("/mtaps/feedback") >= len(config.session_teachers))


def leave_sender(node, auth=None):
    """send_leave(teacher_id, episode): a LEAVE on behalf of a teacher whose process died, signed with its key
    when the session has it."""
    from mtaps_interfaces.msg import TeacherEvent
    from mtaps_ros.nodes import convert, qos
    from mtaps_ros.nodes.admission import sign_message
    events = qos.publisher(node, TeacherEvent, "teacher_events")

    def send(teacher_id, episode):
        msg = convert.teacher_event(teacher_id, TeacherEvent.LEAVE, episode, node.get_clock().now().to_msg(),
                                    description="sent by mtaps session: the teacher's process died")
        events.publish(sign_message(auth.leave_signer(teacher_id) if auth else None, "teacher_event", msg))
    return send


def start_problem(children, otherwise):
    """Why the session could not start: a node that ended (its log's tail), else `otherwise`."""
    failed = children.failed()
    return f"{failed[0]} ended ({exit_text(failed[1])}):\n{children.tail(failed[0])}" if failed else otherwise


class Interrupted(Exception):
    """The session got SIGINT or SIGTERM; raised from the spin loop, never from the signal handler."""


def spin_until(executor, observer, predicate, timeout, stop=None):
    """Spin until `predicate()` holds or `timeout` passes; Interrupted once `stop` (a StopRequest) is set.
    The signal only sets a flag: an exception raised inside a handler can land in rclpy's C++ while it
    takes a message and surface as a pybind11 error instead of stopping the session. After each wake-up the
    observer takes what else is queued, and the loop rests OBSERVER_REST_S: the session needs its log
    within a fraction of a second, not each message at once, and every wake-up takes CPU from the nodes."""
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        if stop is not None and stop.requested:
            raise Interrupted
        executor.spin_once(timeout_sec=0.05)
        observer.drain()
        time.sleep(OBSERVER_REST_S)
    return predicate()


def run(args):
    from mtaps_ros.nodes import dds_profile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from mtaps_ros.core.config import ConfigError, load_config
    try:
        config = load_config(args.config)
        world = (BatchedGrid(config.load_grid()), config.shared.max_moves)
    except (ConfigError, MapError) as error:
        print(f"mtaps session: {shown(error)}", file=sys.stderr)
        return 2
    try:
        auth = session_auth(config, args.keystore)
    except SessionAuthError as error:
        print(f"mtaps session: {shown(error)}", file=sys.stderr)
        return 2
    log = SessionLog(config.episodes, teachers=set(config.session_teachers),
                     world=world)
    log_dir = args.logs or tempfile.mkdtemp(prefix="mtaps-session-")
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    children = Children(log_dir)
    # Our handlers, not rclpy's: rclpy's would shut the context down under the final spin below. A stopped
    # session still stops its nodes by pid; SIGINT counts also when the session was started with it ignored.
    stop = StopRequest()
    dds_profile.apply()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    from mtaps_ros.nodes.observer import SessionObserver
    gate = auth.observer_gate(lambda line: print(f"mtaps session: {line}", file=sys.stderr, flush=True))
    observer = SessionObserver(log, admit=lambda kind, msg: auth.admit(gate, kind, msg))
    executor = SingleThreadedExecutor()
    executor.add_node(observer)
    watch_paced(executor, config)       # the experimenter's view while a paced session runs (mtaps_ros/cli/watch.py)
    started = time.monotonic()
    problem, supervisor = None, None
    try:
        config_path = Path(args.config).resolve()
        for name, argv in node_commands(config_path, config, args.record, auth):
            if name == "learner_node" and not spin_until(
                    executor, observer, lambda: discovered(observer, config) or children.failed(),
                    DISCOVERY_TIMEOUT_S, stop):
                problem = start_problem(children, f"the env and teacher nodes were not discovered within "
                                                  f"{DISCOVERY_TIMEOUT_S:.0f} s")
                break
            children.start(name, argv)
            if name == "recorder" and not spin_until(
                    executor, observer,
                    lambda: observer.count_subscribers("/mtaps/transition") >= 2 or children.failed(),
                    DISCOVERY_TIMEOUT_S, stop):
                problem = start_problem(children, f"the recorder did not subscribe within {DISCOVERY_TIMEOUT_S:.0f} s")
                break
        if problem is None:
            supervisor = Supervisor(children, log, config_path, config, args.record, leave_sender(observer, auth),
                                    auth=auth)
            spin_until(executor, observer, lambda: log.complete or supervisor.must_stop(), args.timeout, stop)
            finished = log.complete or supervisor.learner_finished
            if finished:        # the env's FINISHED reaches the teachers: each says LEAVE and exits by itself
                spin_until(executor, observer,
                           lambda: not any(map(children.running, teacher_names(children.procs))),
                           TEACHERS_LEAVE_S, stop)
            if supervisor.problem:
                problem = supervisor.problem
            elif not finished:
                problem = f"the session did not finish {config.episodes} episodes within {args.timeout:.0f} s"
        seconds = time.monotonic() - started
    except Interrupted:
        problem, seconds = "interrupted", time.monotonic() - started
    finally:
        children.stop_all()
        spin_until(executor, observer, lambda: False, 0.2)        # the teachers' LEAVE and last status
        observer.destroy_node()
        rclpy.try_shutdown()
        if supervisor is not None:
            supervisor.repair_dead_parts()
        auth.close()
    print(f"session {args.config}: " + log.summary(seconds))
    print("\n" + auth.summary(gate))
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
    session_parser = argparse.ArgumentParser(prog="python -m mtaps_ros.cli.session", description=__doc__)
    configure(session_parser)
    sys.exit(run(session_parser.parse_args()))
