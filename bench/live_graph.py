"""Runs one lockstep session graph in real processes over DDS and measures it: either the real nodes
(env_node, the oracle teachers, learner_node, started as the README starts them by hand, with the session's
params file) or the bare-rclpy graph of the same shape (bench/bare_graph.py). This process is the
observer in both, as `mtaps session`'s is: it subscribes to the Transitions, Feedback and LearnerStatus.

Measured per run: the steps and steps/s between the first and the last Transition (their header stamps);
each process's CPU seconds between the observer receiving the first and the last Transition, per step; the
learner's resident memory (VmRSS at the last step, VmHWM); and the time from each Feedback's header stamp to
the learner applying it (learner_node logs it at exit, the bare learner writes it).

Used by bench/nodes_session.py and bench/many_teachers.py; not a command of its own."""
import json
import os
import re
import statistics
import sys
import time
from dataclasses import dataclass, field
from dataclasses import replace as dataclass_replace
from pathlib import Path

import yaml

from mtaps_ros.processes import start as start_process, stop as stop_process

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
VENV = Path(sys.prefix)
EXE_DIR = VENV / "lib" / "mtaps_ros"
BARE = BENCH / "bare_graph.py"
LATENCY = re.compile(r"applied (\d+) feedback messages; stamp to applied: median ([\d.]+) ms, "
                     r"p95 ([\d.]+) ms, max ([\d.]+) ms")
DISCOVERY_TIMEOUT_S = 60.0
# Runs a script under cProfile timing CPU (process_time), not wall time: on a loaded machine a wall-clock
# profile charges the waits for a core to whatever call was running.
PROFILED = """import cProfile, runpy, sys, time
out, sys.argv = sys.argv[1], sys.argv[2:]
profile = cProfile.Profile(time.process_time)
module = sys.argv[0] == "-m"
sys.argv = sys.argv[1:] if module else sys.argv
try:
    if module:
        profile.runcall(runpy.run_module, sys.argv[0], run_name="__main__", alter_sys=True)
    else:
        profile.runcall(runpy.run_path, sys.argv[0], run_name="__main__")
except SystemExit:
    pass
finally:
    profile.dump_stats(out)
"""
STOP_TIMEOUT_S = 20.0

sys.path.insert(0, str(BENCH))
from bag_io import cpu_seconds, ros_env  # noqa: E402  (ros_env: PYTHONPATH is this tree)


def hold_free_domain():
    """(domain, lock): a ROS_DOMAIN_ID no test or bench holds (mtaps_ros/domains.py), held until the lock is
    closed, so no other run's nodes share the domain with this one."""
    from mtaps_ros import domains
    return domains.hold_any() or sys.exit("no free ROS_DOMAIN_ID (1-100)")


def memory_kb(pid):
    """(VmRSS, VmHWM) of a live process in kB."""
    fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
    return int(fields["VmRSS"].split()[0]), int(fields["VmHWM"].split()[0])


@dataclass
class Run:
    kind: str                       # "nodes" or "bare"
    teachers: int
    steps: int = 0
    rate: float = 0.0               # steps/s between the first and last Transition stamps
    latency_median_ms: float = None
    latency_p95_ms: float = None
    cpu_per_step_ms: dict = field(default_factory=dict)    # "learner", "env", "teachers" (sum), "all"
    learner_rss_kb: int = 0
    learner_hwm_kb: int = 0
    statuses: int = 0
    log_dir: str = ""


class Observer:
    """An rclpy node in this process: counts the steps' Transitions (keeping their stamps; a Transition sent
    again for a re-requested step counts once), Feedback and LearnerStatus,
    and samples the processes' CPU at the first Transition and at the session's last, `last_step`
    (episode, step)."""

    def __init__(self, last_step):
        from rclpy.node import Node
        from mtaps_ros.nodes import qos
        from mtaps_interfaces.msg import Feedback, LearnerStatus, Transition
        self.node = Node("bench_observer")
        self.last_step, self.stamps, self.seen, self.feedback, self.statuses = last_step, [], set(), 0, 0
        self.pids, self.cpu_first, self.cpu_last, self.memory = {}, None, None, None
        self.transitions = qos.subscription(self.node, Transition, "transition", self.on_transition)
        self.feedbacks = qos.subscription(self.node, Feedback, "feedback", self.on_feedback)
        qos.subscription(self.node, LearnerStatus, "status", self.on_status)

    def on_transition(self, msg):
        if (msg.episode, msg.step) in self.seen:
            return              # the env's answer to a re-requested Action: the same step again
        self.seen.add((msg.episode, msg.step))
        self.stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        if len(self.stamps) == 1:
            self.cpu_first = self.sample()
        if (msg.episode, msg.step) == self.last_step and self.cpu_last is None:
            self.cpu_last = self.sample()
            self.memory = memory_kb(self.pids["learner"])

    def on_feedback(self, msg):
        self.feedback += 1

    def on_status(self, msg):
        self.statuses += 1

    def sample(self):
        return {name: cpu_seconds(pid) for name, pid in self.pids.items()}

    def discovered(self, teachers):
        """The env's and every teacher's publishers are matched (not only seen in the graph): the bare
        learner does not wait for this observer, so it must hear the first step."""
        return self.transitions.get_publisher_count() >= 1 and self.feedbacks.get_publisher_count() >= teachers


def session_config(teachers, episodes, out, map_name="env_a", seed=0):
    """A lockstep DM-TAPS session params file with `teachers` oracles t00, t01, ... present from the first
    episode to the last: perfect, biased right and biased left in turn. Returns (path, teacher ids)."""
    ids = [f"t{n:02d}" for n in range(teachers)]
    models = [{"model": "perfect"}, {"model": "biased", "prefer": "right"}, {"model": "biased", "prefer": "left"}]
    document = {
        "/**": {"ros__parameters": {"map": map_name, "seed": seed, "trial": 0, "gamma": 0.9, "max_moves": 40}},
        "env_node": {"ros__parameters": {"mode": "lockstep", "feedback_timeout": 2.0, "episodes": episodes}},
        "learner_node": {"ros__parameters": {"algorithm": "dm_taps", "tau": 0.1, "theta": 0.01, "confidence": 1.0,
                                             "max_teachers": max(100, teachers)}},
        "mtaps": {"ros__parameters": {"episodes": episodes, "teachers": ids}},
    }
    for n, teacher_id in enumerate(ids):
        document[teacher_id] = {"ros__parameters": dict(models[n % 3], likelihood=0.9, accuracy=1.0,
                                                        join_episode=0, leave_episode=-1)}
    out.write_text(yaml.safe_dump(document))
    return out, ids


def headless_steps(config_path):
    """(steps, episodes, (episode, step) of the last step) of the headless runner on the session's learner,
    teachers and trial: what the lockstep session must take, step for step."""
    from mtaps_ros.core.config import Condition, load_config
    from mtaps_ros.core.experiment import run_condition

    class StepCounter:
        steps, last = 0, None

        def transition(self, trial, episode, step, *args):
            self.steps, self.last = self.steps + 1, (episode, step)

        def __getattr__(self, name):
            return lambda *args: None

    config = load_config(config_path)
    session = dataclass_replace(config, conditions={"session": Condition("session", config.learner,
                                                                         config.session_teachers)})
    counter = StepCounter()
    run_condition(session, "session", trial_ids=(config.shared.trial,), observer=counter)
    return counter.steps, config.episodes, counter.last


class Processes:
    """Child processes, each logging to DIR/NAME.log, stopped by pid."""

    def __init__(self, env, log_dir, profile=()):
        self.env, self.log_dir, self.procs, self.profile = env, Path(log_dir), {}, set(profile)

    def start(self, name, argv):
        if name in self.profile:
            script = argv[1:] if argv[0] == sys.executable else argv
            argv = [sys.executable, "-c", PROFILED, self.log_dir / f"{name}.prof", *script]
        self.procs[name] = start_process(argv, self.log_dir / f"{name}.log", env=self.env)
        return self.procs[name]

    def stop(self, name):
        return stop_process(self.procs[name], timeout=STOP_TIMEOUT_S)

    def stop_all(self, first=()):
        for name in [*first, *[n for n in reversed(self.procs) if n not in first]]:
            self.stop(name)

    def failed(self, names=("env", "learner")):
        """Those of `names` that ended with an error. A teacher that leaves ends by itself and is not polled
        here: left unreaped, its /proc entry keeps its CPU time for the last sample."""
        return [name for name in names if name in self.procs and self.procs[name].poll() not in (None, 0)]


def spin(executor, until, timeout, processes):
    deadline = time.monotonic() + timeout
    while not until() and time.monotonic() < deadline:
        if processes.failed():
            sys.exit(f"{processes.failed()[0]} ended with {processes.procs[processes.failed()[0]].returncode}; "
                     f"logs: {processes.log_dir}")
        executor.spin_once(timeout_sec=0.05)
    return until()


def keyed(keystore, teacher_ids):
    """A key per teacher in `keystore`: (the env's and learner's arguments, {teacher: its arguments})."""
    from mtaps_ros.core.auth import create_key, key_path, open_keystore
    open_keystore(keystore, create=True)
    for teacher_id in teacher_ids:
        create_key(keystore, teacher_id)
    return ["-p", f"keystore:={keystore}"], {t: ["-p", f"key_file:={key_path(keystore, t)}"] for t in teacher_ids}


def run_graph(kind, config_path, teacher_ids, session, domain, log_dir, in_turn=False, timeout=600.0, profile=(),
              source=None):
    """One session graph, `kind` "nodes" or "bare", measured (a Run). `session` is what headless_steps
    gives; the bare graph takes as many steps, in episodes of steps / episodes (rounded) steps, naming
    every teacher at every step or, `in_turn`, one after the other (bench/bare_graph.py --in-turn). The
    processes named in `profile` ("env", "learner", a teacher id) run under cProfile, into LOG_DIR/NAME.prof.
    With `source` (a directory holding an `mtaps_ros` package, e.g. an earlier commit's) the nodes run from
    it (`python -m mtaps_ros.nodes.NODE`) instead of the installed executables, to compare two versions in
    one run."""
    from mtaps_ros.nodes import dds_profile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    env = ros_env(domain, Path(log_dir))
    if source:
        env["PYTHONPATH"] = str(source)
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    processes = Processes(env, log_dir, profile)
    dds_profile.apply()
    rclpy.init(args=[])
    steps, episodes, last_step = session
    episode_length = max(1, round(steps / episodes))
    if kind == "bare":
        last_step = divmod(steps - 1, episode_length)
    observer = Observer(last_step)
    executor = SingleThreadedExecutor()
    executor.add_node(observer.node)
    bare_out = Path(log_dir) / "bare_learner.json"
    ros_args = ["--ros-args", "--params-file", str(config_path)]
    # the nodes as a session runs them, teachers authenticated (unless an --before package predates it)
    keystore = Path(log_dir) / "keys"
    predates_auth = source and not (Path(source) / "mtaps_ros" / "core" / "auth.py").exists()
    checked, signed = ([], {t: [] for t in teacher_ids}) if predates_auth else keyed(keystore, teacher_ids)

    def exe(name):
        return [sys.executable, "-m", f"mtaps_ros.nodes.{name}"] if source else [EXE_DIR / name]

    try:
        if kind == "nodes":
            processes.start("env", [*exe("env_node"), *ros_args, *checked])
            for teacher_id in teacher_ids:
                processes.start(teacher_id, [*exe("oracle_teacher"), *ros_args, "-r", f"__node:={teacher_id}",
                                             *signed[teacher_id]])
        else:
            processes.start("env", [sys.executable, BARE, "env", "--episode-length", episode_length])
            for teacher_id in teacher_ids:
                processes.start(teacher_id, [sys.executable, BARE, "teacher", teacher_id])
        if not spin(executor, lambda: observer.discovered(len(teacher_ids)), DISCOVERY_TIMEOUT_S, processes):
            sys.exit(f"{kind}: env and teachers not discovered within {DISCOVERY_TIMEOUT_S:.0f} s; logs: {log_dir}")
        if kind == "nodes":
            learner = processes.start("learner", [*exe("learner_node"), *ros_args, *checked,
                                                  "-p", f"wait_for_teachers:=[{', '.join(teacher_ids)}]",
                                                  "-p", "wait_for_subscribers:=1"])
        else:
            learner = processes.start("learner", [sys.executable, BARE, "learner", "--teachers", *teacher_ids,
                                                  "--steps", steps, "--episode-length", episode_length,
                                                  "--out", bare_out, *(["--in-turn"] if in_turn else [])])
        observer.pids = {"learner": learner.pid} | {name: processes.procs[name].pid
                                                    for name in ["env", *teacher_ids]}
        if not spin(executor, lambda: observer.cpu_last is not None, timeout, processes):
            sys.exit(f"{kind}: no last step {last_step} within {timeout:.0f} s ({len(observer.stamps)} of {steps} "
                     f"steps seen); logs: {log_dir}")
        if kind == "bare":
            spin(executor, lambda: learner.poll() is not None, STOP_TIMEOUT_S, processes)
        processes.stop_all(first=teacher_ids)       # teachers first, as mtaps session stops them
    finally:
        processes.stop_all(first=teacher_ids)
        observer.node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return measured(kind, observer, teacher_ids, processes, bare_out, log_dir)


def measured(kind, observer, teacher_ids, processes, bare_out, log_dir):
    stamps = observer.stamps
    run = Run(kind, len(teacher_ids), steps=len(stamps), rate=(len(stamps) - 1) / (stamps[-1] - stamps[0]),
              statuses=observer.statuses, log_dir=str(log_dir))
    first, last = observer.cpu_first, observer.cpu_last
    used = {name: last[name] - first[name] for name in last}
    per_step = 1000.0 / (len(stamps) - 1)
    run.cpu_per_step_ms = {"learner": used["learner"] * per_step, "env": used["env"] * per_step,
                           "teachers": sum(used[t] for t in teacher_ids) * per_step,
                           "all": sum(used.values()) * per_step}
    run.learner_rss_kb, run.learner_hwm_kb = observer.memory
    if kind == "nodes":
        found = LATENCY.search((Path(log_dir) / "learner.log").read_text())
        if found:
            run.latency_median_ms, run.latency_p95_ms = float(found.group(2)), float(found.group(3))
    else:
        ms = sorted(1000 * x for x in json.loads(bare_out.read_text())["latencies"])
        run.latency_median_ms, run.latency_p95_ms = statistics.median(ms), ms[int(0.95 * (len(ms) - 1))]
    return run


def spread(values, digits=2):
    """'median (min-max)' of a list of numbers, or the one number: on a shared machine the range is wide."""
    low, high = min(values), max(values)
    if len(values) == 1:
        return f"{low:.{digits}f}"
    return f"{statistics.median(values):.{digits}f} ({low:.{digits}f}-{high:.{digits}f})"


def run_rounds(variants, config_path, teacher_ids, session, domain, work_dir, repeats, in_turn=False, report=None):
    """`repeats` rounds of one run per variant ({name: source}: "bare" is the bare graph, any other name the
    nodes, from `source` or installed when it is None), the order rotated each round so that none always
    goes first. Returns [{name: Run}] per round; `report(run)` is called after each run."""
    names = list(variants)
    rounds = []
    for repeat in range(repeats):
        runs = {}
        for name in names[repeat % len(names):] + names[:repeat % len(names)]:
            kind = "bare" if name == "bare" else "nodes"
            runs[name] = run_graph(kind, config_path, teacher_ids, session, domain, Path(work_dir) / f"{name}{repeat}",
                                   in_turn=in_turn, source=variants[name])
            runs[name].kind = name
            if kind == "nodes" and runs[name].steps != session[0]:
                sys.exit(f"{name}: the session took {runs[name].steps} steps, the headless runner {session[0]}")
            if report:
                report(runs[name])
        rounds.append(runs)
    return rounds


def variants_with(before):
    """The variants of a comparison: the installed nodes and the bare graph, and the nodes of `before`."""
    return {"nodes": None, "bare": None} | ({"before": Path(before).resolve()} if before else {})
