#!/usr/bin/env python3
"""Many teacher processes at once (issue 8, item 5): lockstep live sessions with 1, 5 and 20 oracle teacher
processes, each against the bare-rclpy fan-in of the same topology (bench/bare_graph.py: the same number of
teacher processes publishing Feedback to one env and one learner process, the same message types, QoS and
executor, no learning), run back to back, alternating which goes first, --repeats times per count.

Printed per teacher count, as ranges over the repeats: steps/s of the session and of the bare graph and
their ratio; the learner's CPU per step, the bare learner's, and the difference (what learning and the
node's checks, status and heartbeats cost); the learner's resident memory (VmRSS at the last step) against
the bare learner's and against the bytes of its tables (`bench/teachers.py`'s count: Q_g, F_g and every
present teacher's tables, built in this process), and the bytes of one LearnerStatus's tables.

Every teacher is present for the whole session (perfect, biased right, biased left in turn, ids t00...),
--episodes episodes of --map. The per-step cost of the core alone, with up to 100 teachers, is
bench/teachers.py's.

Usage: .venv/bin/python bench/many_teachers.py [--teachers 1 5 20] [--episodes 60] [--repeats 2]
       [--map env_a | --map-size N] [--before DIR]"""
import argparse
import sys
import tempfile
from pathlib import Path

import yaml

from live_graph import headless_steps, hold_free_domain, run_rounds, session_config, spread, variants_with
from teachers import memory

from mtaps_ros.core.config import resolve_map
from mtaps_ros.core.gridworld import load_map


def open_map(size, out):
    """An open size x size map file: start in the middle of the top row, a goal in each bottom corner."""
    rows = ["." * (size // 2) + "S" + "." * (size - size // 2 - 1)] + ["." * size] * (size - 2) \
        + ["G" + "." * (size - 2) + "G"]
    out.write_text(yaml.safe_dump({"name": f"open{size}", "grid": "\n".join(rows)}))
    return out


def report(run):
    cpu = run.cpu_per_step_ms
    print(f"{run.teachers:3d} teachers, {run.kind:>6}: {run.steps} steps, {run.rate:.1f} steps/s, CPU/step learner "
          f"{cpu['learner']:.3f} ms, all processes {cpu['all']:.3f} ms, latency median {run.latency_median_ms:.2f} ms, "
          f"learner RSS {run.learner_rss_kb / 1024:.1f} MB", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--teachers", type=int, nargs="+", default=[1, 5, 20])
    parser.add_argument("--episodes", type=int, default=60, help="episodes a session (60)")
    parser.add_argument("--repeats", type=int, default=2, help="rounds of runs per teacher count (2)")
    parser.add_argument("--map", default="env_a", help="a map name of config/maps or a map file (env_a)")
    parser.add_argument("--map-size", type=int, help="instead of --map, an open N x N map (start at the top's "
                                                     "middle, goals in the bottom corners): tables that weigh")
    parser.add_argument("--before", metavar="DIR", help="also run the nodes of the mtaps_ros package in DIR "
                                                        "(as bench/nodes_session.py --before)")
    args = parser.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)
    variants = variants_with(args.before)
    domain, lock = hold_free_domain()
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_many_teachers_") as tmp, lock:
        if args.map_size:
            args.map = str(open_map(args.map_size, Path(tmp) / "open.yaml"))
        grid = load_map(resolve_map(args.map, None))
        for count in args.teachers:
            config, ids = session_config(count, args.episodes, Path(tmp) / f"teachers{count}.yaml", args.map)
            rounds = run_rounds(variants, config, ids, headless_steps(config), domain, Path(tmp) / str(count),
                                args.repeats, report=report)
            _, table_bytes = memory(count, grid.num_states, "shared")
            status_bytes = (1 + count) * 2 * grid.num_states * grid.num_actions * 8     # Q and F of each entry
            results.append((count, rounds, table_bytes, status_bytes))
    print(f"\nmap {grid.name} ({grid.num_states} states), {args.episodes} episodes, ranges over {args.repeats} "
          f"rounds; CPU in ms per step, memory in MB")
    print(f"{'teachers':>8} {'nodes':>6} {'steps/s':>13} {'bare':>13} {'ratio':>11} {'learner_cpu':>13} "
          f"{'bare_cpu':>13} {'extra_cpu':>13} {'rss':>11} {'bare_rss':>11} {'extra_rss':>11} {'tables':>8} "
          f"{'status':>8}")
    for count, rounds, table_bytes, status_bytes in results:
        bare = [r["bare"] for r in rounds]
        for kind in [k for k in variants if k != "bare"]:
            nodes = [r[kind] for r in rounds]
            cpu_n = [r.cpu_per_step_ms["learner"] for r in nodes]
            cpu_b = [r.cpu_per_step_ms["learner"] for r in bare]
            rss_n = [r.learner_rss_kb / 1024 for r in nodes]
            rss_b = [r.learner_rss_kb / 1024 for r in bare]
            print(f"{count:8d} {kind:>6} {spread([r.rate for r in nodes], 1):>13} "
                  f"{spread([r.rate for r in bare], 1):>13} "
                  f"{spread([n.rate / b.rate for n, b in zip(nodes, bare)]):>11} {spread(cpu_n, 3):>13} "
                  f"{spread(cpu_b, 3):>13} {spread([n - b for n, b in zip(cpu_n, cpu_b)], 3):>13} "
                  f"{spread(rss_n, 1):>11} {spread(rss_b, 1):>11} "
                  f"{spread([n - b for n, b in zip(rss_n, rss_b)], 1):>11} {table_bytes / 2 ** 20:8.3f} "
                  f"{status_bytes / 2 ** 20:8.3f}")
    print("ratio = session steps/s over the bare graph's in the same round; extra = session minus bare; tables = "
          "Q_g, F_g and the present teachers' tables (q_init shared); status = the tables one LearnerStatus carries")
    return 0


if __name__ == "__main__":
    sys.exit(main())
