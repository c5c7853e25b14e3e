#!/usr/bin/env python3
"""Measure a lockstep live session against the headless runner, side by side, on the same config and trial:
steps per second of each and their ratio, and the time from a Feedback's header stamp to the learner
applying it (the learner logs that at shutdown).

Usage: .venv/bin/python bench/nodes_session.py [CONFIG] (default config/sessions/demo.yaml). Runs real
processes over DDS (ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST here)."""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LATENCY = re.compile(r"applied (\d+) feedback messages; stamp to applied: median ([\d.]+) ms, "
                     r"p95 ([\d.]+) ms, max ([\d.]+) ms")


def live(config):
    """(steps, steps/s between the first and last transition, latency match) of one `mtaps session`."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "session.json"
        done = subprocess.run([Path(sys.prefix) / "bin" / "mtaps", "session", config, "--json", out],
                              env=env, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            sys.exit(f"mtaps session failed:\n{done.stdout}\n{done.stderr}")
        transitions = json.loads(out.read_text())["transitions"]
    log_dir = re.search(r"node logs: (\S+)", done.stdout).group(1)
    latency = LATENCY.search((Path(log_dir) / "learner_node.log").read_text())
    seconds = transitions[-1]["stamp"] - transitions[0]["stamp"]
    return len(transitions), (len(transitions) - 1) / seconds, latency


def headless(config_path):
    """(steps, steps/s) of the headless runner on the session's learner, teachers and trial."""
    from mtaps_ros.core.config import Condition, load_config
    from mtaps_ros.core.experiment import run_condition

    class StepCounter:
        steps = 0

        def transition(self, *args):
            self.steps += 1

        def __getattr__(self, name):
            return lambda *args: None

    config = load_config(config_path)
    session = replace(config, conditions={"session": Condition("session", config.learner, config.session_teachers)})
    counter = StepCounter()
    started = time.perf_counter()
    run_condition(session, "session", trial_ids=(config.shared.trial,), observer=counter)
    return counter.steps, counter.steps / (time.perf_counter() - started)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default=str(ROOT / "config" / "sessions" / "demo.yaml"))
    args = parser.parse_args()
    live_steps, live_rate, latency = live(args.config)
    runner_steps, runner_rate = headless(args.config)
    print(f"config {args.config}")
    print(f"lockstep live session: {live_steps} steps, {live_rate:.1f} steps/s")
    print(f"headless runner:       {runner_steps} steps, {runner_rate:.1f} steps/s (same steps: "
          f"{'yes' if runner_steps == live_steps else 'NO'})")
    print(f"live / headless:       {live_rate / runner_rate:.4f}")
    if latency:
        count, median, p95, worst = latency.groups()
        print(f"feedback stamp -> applied by the learner ({count} messages): median {median} ms, "
              f"p95 {p95} ms, max {worst} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
