"""A feedback flood against a live lockstep session (issue 7): 10 rogue ids at 100 Hz each plus one at full rate,
for 20 s in the middle of a lockstep session taught by two oracles, its nodes started by hand (one process
each), or under `mtaps session` (--session). Prints the step rate before, during and after the flood and their ratios, the LOST events (a live
teacher falsely lost), and the real teachers' feedback the learner applied against the headless runner's for
the same config (a clean run: the session is deterministic, so they must be equal).

    .venv/bin/python bench/flood.py [--seconds 20] [--episodes 3000] [--session]

Run it on a quiet machine: the rogue processes take CPU from the session (that is the point), and so does
anything else running."""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
CONFIG = """
/**:
  ros__parameters: {map: env_a, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: lockstep, feedback_timeout: 2.0, episodes: EPISODES}
learner_node:
  ros__parameters: {algorithm: dm_taps, theta: 0.01, tau: 0.1, wait_for_teachers: [biased_right, biased_left]}
biased_right:
  ros__parameters: {model: biased, prefer: right, likelihood: 0.9, join_episode: 0, leave_episode: -1}
biased_left:
  ros__parameters: {model: biased, prefer: left, likelihood: 0.9, join_episode: 0, leave_episode: -1}
mtaps:
  ros__parameters: {episodes: EPISODES, teachers: [biased_right, biased_left]}
"""


def rate(stamps, start, end):
    inside = [s for s in stamps if start <= s < end]
    return (len(inside) - 1) / (inside[-1] - inside[0]) if len(inside) > 1 else 0.0


def observe(env, out, seconds):
    """A child process that records only the Transitions' stamps and the TeacherEvents (cheap), as JSON."""
    code = f"""
import json, time, rclpy
from mtaps_ros.nodes import dds_profile, qos
from mtaps_ros.nodes.runtime import StopRequest
from mtaps_interfaces.msg import TeacherEvent, Transition
dds_profile.apply()
rclpy.init()
stop = StopRequest()
node = rclpy.create_node("flood_observer")
stamps, events = [], []
qos.subscription(node, Transition, "transition", lambda m: stamps.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))
qos.subscription(node, TeacherEvent, "teacher_events", lambda m: events.append([m.teacher_id, m.kind]))
end = time.monotonic() + {seconds}
while not stop.requested and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
open({str(out)!r}, "w").write(json.dumps({{"stamps": stamps, "events": events}}))
"""
    return subprocess.Popen([VENV / "bin" / "python", "-c", code], env=env)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="how long the flood lasts (20)")
    parser.add_argument("--episodes", type=int, default=3000, help="the session's episodes (3000)")
    parser.add_argument("--lead", type=float, default=10.0, help="seconds from the start to the flood (10)")
    parser.add_argument("--session", action="store_true",
                        help="start the nodes with `mtaps session` (its observer too) instead of by hand")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="mtaps-flood-"))
    config = work / "flood.yaml"
    config.write_text(CONFIG.replace("EPISODES", str(args.episodes)))
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "191"),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(work / "ros_log"))
    observer = observe(env, work / "seen.json", 600)
    if args.session:
        started = "under mtaps session"
        session_log = open(work / "session.log", "w")
        nodes = [subprocess.Popen([VENV / "bin" / "mtaps", "session", config, "--timeout", "900", "--logs",
                                   work], env=env, stdout=session_log, stderr=subprocess.STDOUT)]
    else:
        started = "nodes started by hand"
        ros_args = ["--ros-args", "--params-file", str(config)]
        exe = VENV / "lib" / "mtaps_ros"
        logs = {name: open(work / f"{name}.log", "w") for name in ("env_node", "biased_right", "biased_left",
                                                                  "learner_node")}
        trusted = ["-p", "authentication:=false"]         # the flood is the point here, not authentication
        nodes = [subprocess.Popen([exe / "env_node", *ros_args, *trusted], env=env, stdout=logs["env_node"],
                                  stderr=subprocess.STDOUT)]
        nodes += [subprocess.Popen([exe / "oracle_teacher", *ros_args, "-r", f"__node:={t}"], env=env,
                                   stdout=logs[t], stderr=subprocess.STDOUT) for t in ("biased_right", "biased_left")]
        nodes.append(subprocess.Popen([exe / "learner_node", *ros_args, *trusted], env=env,
                                      stdout=logs["learner_node"], stderr=subprocess.STDOUT))
    time.sleep(args.lead)
    flood_start = time.time()
    rogue = subprocess.run([VENV / "bin" / "python", ROOT / "test" / "scripts" / "rogue.py", "flood", "--ids", "10",
                            "--rate", "100", "--full", "1", "--seconds", str(args.seconds)], env=env,
                           capture_output=True, text=True)
    flood_end = time.time()
    codes = [node.wait(900) for node in nodes]
    observer.send_signal(2)
    observer.wait(30)
    seen = json.loads((work / "seen.json").read_text())
    stamps = sorted(seen["stamps"])
    before = rate(stamps, stamps[0], flood_start)
    during = rate(stamps, flood_start + 1.0, flood_end)
    after = rate(stamps, flood_end + 1.0, stamps[-1] + 1)
    sent = json.loads(rogue.stdout.strip().splitlines()[-1])["messages"]
    print(f"{started}, exit codes {codes}")
    print(f"flood: {sent} Feedback messages from 11 rogue ids in {flood_end - flood_start:.1f} s "
          f"({sent / (flood_end - flood_start):.0f}/s)")
    print(f"steps/s before {before:.0f}, during {during:.0f} ({during / before:.2f}x), "
          f"after {after:.0f} ({after / before:.2f}x)")
    if flood_end > stamps[-1]:
        print("the session ended before the flood did: raise --episodes")
    lost = [teacher for teacher, kind in seen["events"] if kind == 2]
    print(f"LOST events: {len(lost)} {lost}")

    from mtaps_ros.core.config import Condition, load_config
    from mtaps_ros.core.experiment import run_condition
    loaded = load_config(config)
    counts = {}

    class Counts:
        def feedback(self, trial, teacher_id, episode, step, state, action, value):
            counts.setdefault(teacher_id, [0, 0, 0])[(0, 1, 2)[{1: 0, -1: 1, 0: 2}[int(value)]]] += 1

        def __getattr__(self, name):
            return lambda *args: None
    run_condition(replace(loaded, conditions={"s": Condition("s", loaded.learner, loaded.session_teachers)}), "s",
                  trial_ids=(0,), observer=Counts())
    learner_log = (work / "learner_node.log").read_text()
    print("headless runner (a clean run), feedback positive/negative/abstain: "
          + ", ".join(f"{t} {'/'.join(map(str, c))}" for t, c in sorted(counts.items())))
    for line in learner_log.splitlines():
        if line.startswith(("feedback applied", "refused and recovered")):
            print(f"learner: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
