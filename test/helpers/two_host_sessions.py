"""Sessions across the two namespaces of netns.py (env, learner and observer on host A, the oracles on host B)
and what is measured on them: shared by test_two_hosts.py and bench/two_hosts.py."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import yaml

from helpers.netns import DDS_ENV
from helpers.ros_observer import ObservedLog

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SCRIPTS = HERE.parent / "scripts"
MTAPS = Path(sys.prefix) / "bin" / "mtaps"
RESULT_FIELDS = ("episode", "step", "state", "action", "reward", "next_state", "done", "truncated", "feedback_from")


def host_env(ros_env):
    """A test's ROS environment, with discovery over the link (SUBNET, UDP only)."""
    return dict(ros_env, **DDS_ENV)


def session_across(hosts, env, config, out_dir, timeout=150):
    """Runs `mtaps session CONFIG` split over the hosts; (exit code, the session's JSON or None, seconds)."""
    out = Path(out_dir) / "across.json"
    started = time.monotonic()
    done = subprocess.run(hosts.argv("a", sys.executable, SCRIPTS / "netns_session.py", hosts.names["b"], config,
                                     "--json", out, "--logs", Path(out_dir) / "across-logs",
                                     "--timeout", timeout - 30),
                          env=host_env(env), capture_output=True, text=True, timeout=timeout)
    return done.returncode, (json.loads(out.read_text()) if out.exists() else None), time.monotonic() - started


def session_local(env, config, out_dir, timeout=120):
    out = Path(out_dir) / "local.json"
    done = subprocess.run([MTAPS, "session", config, "--json", out], env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, done.stderr
    return json.loads(out.read_text())


def result(log):
    """What a lockstep session must reproduce: every transition (feedback_from included), every distinct
    feedback message, and the learner's final tables. A feedback message seen twice is a teacher's answer to
    a re-requested Action (the learner asks again after reply_timeout and drops the repeat): duplicates()
    counts those apart."""
    status = log["statuses"][-1]
    return ([tuple(json.dumps(row[k]) for k in RESULT_FIELDS) for row in log["transitions"]],
            sorted({json.dumps(row, sort_keys=True) for row in log["feedback"]}),
            (status["global_q"], status["global_f"], status["merged_weights"]))


def duplicates(log):
    """Feedback messages seen more than once (answers to re-requested Actions)."""
    return len(log["feedback"]) - len({json.dumps(row, sort_keys=True) for row in log["feedback"]})


def differences(local, across):
    """{what: count} of how a session across the link differs from the local one (empty: equal)."""
    mine, theirs = result(local), result(across)
    found = {}
    steps = min(len(mine[0]), len(theirs[0]))
    feedback_from = sum(a[-1] != b[-1] for a, b in zip(mine[0][:steps], theirs[0][:steps]))
    if feedback_from:
        found["steps whose feedback_from differs"] = feedback_from
    if mine[0] != theirs[0]:
        found["transitions differ"] = 1
    if mine[1] != theirs[1]:
        found["feedback messages missing"] = len(set(mine[1]) - set(theirs[1]))
        found["feedback messages extra"] = len(set(theirs[1]) - set(mine[1]))
    if mine[2] != theirs[2]:
        found["final tables differ"] = 1
    return found


def learner_log_figures(log_dir):
    """(re-requests, feedback applied per teacher) from the learner's summary in a session's --logs DIR."""
    text = (Path(log_dir) / "learner_node.log").read_text(errors="replace")
    re_requests = re.search(r"re-requests (\d+)", text)
    applied = re.search(r"feedback applied \(positive/negative/abstain\): (.*)", text)
    per_teacher = {}
    for part in (applied.group(1).split(", ") if applied and applied.group(1) != "none" else []):
        teacher, counts = part.rsplit(" ", 1)
        per_teacher[teacher] = sum(map(int, counts.split("/")))
    return int(re_requests.group(1)) if re_requests else 0, per_teacher


def lost_events(log):
    return [event for event in log["events"] if event["kind"] == "LOST"]


def long_session_config(out_dir, episodes=400):
    """The demo with one teacher present throughout (biased_right, never leaving) and many episodes."""
    config = yaml.safe_load((ROOT / "config" / "sessions" / "demo.yaml").read_text())
    config["env_node"]["ros__parameters"]["episodes"] = episodes
    config["mtaps"]["ros__parameters"].update(episodes=episodes, teachers=["biased_right"])
    config["learner_node"]["ros__parameters"]["wait_for_teachers"] = ["biased_right"]
    config["biased_right"]["ros__parameters"]["leave_episode"] = -1
    del config["biased_left"]
    path = Path(out_dir) / "long.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def stop(proc):
    """Ctrl-C a child we started (by pid), then kill -9 it after 15 s."""
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(5)


def observe(hosts, side, env, path):
    """ros_observer.py on host `side`, writing to `path`; returns the process once it has written."""
    observer = subprocess.Popen(hosts.argv(side, sys.executable, HERE / "ros_observer.py", path),
                                env=host_env(env), stdin=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 30
    while not Path(path).exists() and observer.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    return observer


def paced_config(out_dir, rate):
    """The demo session with the env paced at `rate` steps a second."""
    config = yaml.safe_load((ROOT / "config" / "sessions" / "demo.yaml").read_text())
    config["env_node"]["ros__parameters"].update(mode="paced", rate=rate)
    path = Path(out_dir) / "paced.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def paced_across(hosts, env, out_dir, rate=4.0):
    """A paced demo session across the link, with an observer on host B beside the teachers: the distinct
    feedback messages they sent (seen on B, before the link) against what the learner applied (its summary).
    Returns {"code": exit code, "sent": {teacher: n}, "applied": {teacher: n}, "re_requests": n}."""
    observer = observe(hosts, "b", env, Path(out_dir) / "sent.jsonl")
    try:
        code, _, _ = session_across(hosts, env, paced_config(out_dir, rate), out_dir)
    finally:
        stop(observer)
    sent = ObservedLog(Path(out_dir) / "sent.jsonl").feedback
    distinct = {json.dumps(row, sort_keys=True): row["teacher_id"] for row in sent}
    re_requests, applied = learner_log_figures(Path(out_dir) / "across-logs")
    return {"code": code, "sent": dict(Counter(distinct.values())), "applied": applied, "re_requests": re_requests}


def cut_and_restore(hosts, env, out_dir, cut_after_s=6.0, cut_for_s=5.0, watch_after_s=10.0):
    """A long lockstep session across the link: cut it `cut_after_s` after stepping began, restore it
    `cut_for_s` later, watch `watch_after_s` more. Returns {"lost_after_cut_s": s or None, "false_lost": n,
    "readmitted_after_restore_s": s or None, "readmitted_by": "learner" | "teacher" | None, "steps": n}: the
    LOST event's stamp minus the cut, and the first transition after the restore whose feedback_from names the
    teacher (or its new ARRIVE), minus the restore; who published that ARRIVE (the learner, hearing the
    heartbeat again, or the teacher, seeing its own LOST).
    Stamps and the cut are read on host A's clock (both namespaces share the machine's clock)."""
    observed = Path(out_dir) / "observed.jsonl"
    observer = observe(hosts, "a", env, observed)
    runner = subprocess.Popen(hosts.argv("a", sys.executable, SCRIPTS / "netns_session.py", hosts.names["b"],
                                         long_session_config(out_dir), "--logs", Path(out_dir) / "cut-logs"),
                              env=host_env(env), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    seen = ObservedLog(observed)
    try:
        deadline = time.monotonic() + 60
        while not seen.transitions and time.monotonic() < deadline and runner.poll() is None:
            time.sleep(0.1)
        if not seen.transitions:
            raise RuntimeError("the session across the link did not start stepping within 60 s")
        time.sleep(cut_after_s)
        cut_at = time.time()
        hosts.cut()
        time.sleep(cut_for_s)
        restored_at = time.time()
        hosts.restore()
        time.sleep(watch_after_s)
        log = {"transitions": seen.transitions, "events": seen.events}
    finally:
        for proc in (runner, observer):
            stop(proc)
    lost = [e["stamp"] for e in lost_events(log) if e["teacher_id"] == "biased_right"]
    back = [t["stamp"] for t in log["transitions"] if t["stamp"] > restored_at and "biased_right" in t["feedback_from"]]
    arrivals = [e for e in log["events"] if e["kind"] == "ARRIVE" and e["stamp"] > restored_at]
    back += [e["stamp"] for e in arrivals]
    after_cut = [stamp for stamp in lost if stamp >= cut_at]
    return {"lost_after_cut_s": min(after_cut) - cut_at if after_cut else None,
            "false_lost": sum(stamp < cut_at for stamp in lost),
            "readmitted_after_restore_s": min(back) - restored_at if back else None,
            "readmitted_by": ("learner" if "again" in arrivals[0]["description"] else "teacher") if arrivals else None,
            "steps": len(log["transitions"])}
