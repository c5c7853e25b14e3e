#!/usr/bin/env python3
"""Measure a lockstep live session against the headless runner, side by side, on the same config and trial:
steps per second of each and their ratio, and the time from a Feedback's header stamp to the learner
applying it (the learner logs that at shutdown).

Usage: .venv/bin/python bench/nodes_session.py [CONFIG] [--scale K] (default config/sessions/demo.yaml, its
episodes and teacher schedule stretched K = 10 times, for enough steps to time). Runs real processes over DDS
(ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST here)."""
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

import yaml

ROOT = Path(__file__).resolve().parent.parent
LATENCY = re.compile(r"applied (\d+) feedback messages; stamp to applied: median ([\d.]+) ms, "
                     r"p95 ([\d.]+) ms, max ([\d.]+) ms")


def live(config):
    """(steps, steps/s between the first and last transition, latency match) of one `mtaps session`."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "session.json"
        done = subprocess.run([Path(sys.prefix) / "bin" / "mtaps", "session", config, "--json", out,
                               "--logs", tmp], env=env, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            sys.exit(f"mtaps session failed:\n{done.stdout}\n{done.stderr}")
        transitions = json.loads(out.read_text())["transitions"]
        latency = LATENCY.search((Path(tmp) / "learner_node.log").read_text())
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


def stretched(config, scale, out):
    """`config` with every episode count and join/leave episode multiplied by `scale`, written to `out`."""
    document = yaml.safe_load(Path(config).read_text())
    for section in document.values():
        values = section.get("ros__parameters", {})
        for key in ("episodes", "join_episode", "leave_episode"):
            if isinstance(values.get(key), int) and values[key] > 0:
                values[key] *= scale
    out.write_text(yaml.safe_dump(document))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default=str(ROOT / "config" / "sessions" / "demo.yaml"))
    parser.add_argument("--scale", type=int, default=10, help="stretch the episodes this many times (10)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = stretched(args.config, args.scale, Path(tmp) / "bench.yaml")
        live_steps, live_rate, latency = live(config)
        runner_steps, runner_rate = headless(config)
    print(f"config {args.config}, episodes x{args.scale}")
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
