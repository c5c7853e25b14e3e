#!/usr/bin/env python3
"""A lockstep live session against the bare-rclpy process graph of the same shape (bench/bare_graph.py:
env, learner and teacher processes, the same topics' message types, QoS and executor, no learning), run
back to back, alternating which goes first, --repeats times. Printed per pair and as ranges: steps/s of
each and their ratio (target >= 0.9x), the median time from a Feedback's header stamp to the learner
applying it and its ratio (target <= 1.1x), and each process's CPU per step.

The session is CONFIG (default config/sessions/demo.yaml) with its episodes and teacher schedule stretched
--scale times; its nodes are started as the README starts them by hand, and the bench is the observer
(bench/live_graph.py). The bare graph takes as many steps, in episodes of the session's mean length, with
the session's teacher processes named one at a time in turn when the session's teachers come one after
the other (the demo), else all at once.

With --before DIR (a directory holding an earlier `mtaps_ros` package, e.g. `git archive main mtaps_ros |
tar -x -C DIR`) each repeat also runs the session with the nodes of DIR, in rotating order with the other
two, so that figures before and after a change of the nodes come from the same run.

Usage: .venv/bin/python bench/nodes_session.py [CONFIG] [--scale K] [--repeats R] [--before DIR]"""
import argparse
import sys
import tempfile
from pathlib import Path

import yaml

from live_graph import ROOT, headless_steps, hold_free_domain, run_rounds, spread, variants_with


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


def teachers_in_turn(config_path, teacher_ids):
    """Whether the session's teachers are present one after the other (each joins when the previous leaves)."""
    document = yaml.safe_load(Path(config_path).read_text())
    windows = [(document[t]["ros__parameters"].get("join_episode", 0),
                document[t]["ros__parameters"].get("leave_episode", -1)) for t in teacher_ids]
    return len(windows) > 1 and all(windows[i][1] == windows[i + 1][0] for i in range(len(windows) - 1))


def row(run):
    cpu = run.cpu_per_step_ms
    return (f"{run.kind:>6} {run.steps:6d} {run.rate:8.1f} {run.latency_median_ms:8.2f} {run.latency_p95_ms:7.2f} "
            f"{cpu['learner']:8.3f} {cpu['env']:6.3f} {cpu['teachers']:8.3f} {cpu['all']:6.3f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default=str(ROOT / "config" / "sessions" / "demo.yaml"))
    parser.add_argument("--scale", type=int, default=10, help="stretch the episodes this many times (10)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of runs, rotating the order (3)")
    parser.add_argument("--before", metavar="DIR", help="also run the nodes of the mtaps_ros package in DIR")
    args = parser.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)
    domain, lock = hold_free_domain()
    variants = variants_with(args.before)
    with tempfile.TemporaryDirectory(prefix="bench_nodes_session_") as tmp, lock:
        config = stretched(args.config, args.scale, Path(tmp) / "bench.yaml")
        teacher_ids = list(yaml.safe_load(config.read_text())["mtaps"]["ros__parameters"]["teachers"])
        in_turn = teachers_in_turn(config, teacher_ids)
        session = headless_steps(config)
        steps, episodes, _ = session
        print(f"config {args.config}, episodes x{args.scale}: {steps} steps in {episodes} episodes, teachers "
              f"{teacher_ids}{' in turn' if in_turn else ''}; ROS_DOMAIN_ID {domain}")
        print("  kind  steps  steps/s lat_med   lat95  learner    env teachers    all   (latency ms, CPU ms/step)")
        rounds = run_rounds(variants, config, teacher_ids, session, domain, tmp, args.repeats, in_turn,
                            report=lambda run: print(row(run)))
    for kind in variants:
        cpu = {part: spread([r[kind].cpu_per_step_ms[part] for r in rounds], 3) for part in ("learner", "env", "all")}
        print(f"{kind}: steps/s {spread([r[kind].rate for r in rounds], 1)}; CPU ms per step: learner "
              f"{cpu['learner']}, env {cpu['env']}, all processes {cpu['all']}")
    for kind in [k for k in variants if k != "bare"]:
        rates = [r[kind].rate / r["bare"].rate for r in rounds]
        latencies = [r[kind].latency_median_ms / r["bare"].latency_median_ms for r in rounds]
        extra_cpu = [r[kind].cpu_per_step_ms["all"] - r["bare"].cpu_per_step_ms["all"] for r in rounds]
        learner_cpu = [r[kind].cpu_per_step_ms["learner"] - r["bare"].cpu_per_step_ms["learner"] for r in rounds]
        print(f"{kind} over {args.repeats} rounds: steps/s {kind}/bare {spread(rates)}x (target >= 0.9x); "
              f"stamp->applied {kind}/bare {spread(latencies)}x (target <= 1.1x); extra CPU per step: all processes "
              f"{spread(extra_cpu, 3)} ms, learner {spread(learner_cpu, 3)} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
