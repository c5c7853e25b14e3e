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

Usage: .venv/bin/python bench/many_teachers.py [--teachers 1 5 20] [--episodes 60] [--repeats 2] [--map env_a]"""
import argparse
import sys
import tempfile
from pathlib import Path

from live_graph import headless_steps, hold_free_domain, run_graph, session_config, spread
from teachers import memory

from mtaps_ros.core.config import resolve_map
from mtaps_ros.core.gridworld import load_map


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--teachers", type=int, nargs="+", default=[1, 5, 20])
    parser.add_argument("--episodes", type=int, default=60, help="episodes a session (60)")
    parser.add_argument("--repeats", type=int, default=2, help="pairs of runs per teacher count (2)")
    parser.add_argument("--map", default="env_a", help="a map name of config/maps or a map file (env_a)")
    args = parser.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)
    grid = load_map(resolve_map(args.map, None))
    domain, lock = hold_free_domain()
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_many_teachers_") as tmp, lock:
        for count in args.teachers:
            config, ids = session_config(count, args.episodes, Path(tmp) / f"teachers{count}.yaml", args.map)
            session = headless_steps(config)
            steps, episodes, _ = session
            pairs = []
            for repeat in range(args.repeats):
                order = ("nodes", "bare") if repeat % 2 == 0 else ("bare", "nodes")
                runs = {kind: run_graph(kind, config, ids, session, domain,
                                        Path(tmp) / f"{count}-{kind}{repeat}") for kind in order}
                if runs["nodes"].steps != steps:
                    sys.exit(f"{count} teachers: the session took {runs['nodes'].steps} steps, the runner {steps}")
                pairs.append(runs)
                n, b = runs["nodes"], runs["bare"]
                print(f"{count:3d} teachers, pair {repeat + 1} ({order[0]} first): {steps} steps; steps/s "
                      f"{n.rate:.1f} vs bare {b.rate:.1f} ({n.rate / b.rate:.2f}x); learner CPU/step "
                      f"{n.cpu_per_step_ms['learner']:.3f} vs {b.cpu_per_step_ms['learner']:.3f} ms; all processes "
                      f"{n.cpu_per_step_ms['all']:.3f} vs {b.cpu_per_step_ms['all']:.3f} ms; latency median "
                      f"{n.latency_median_ms:.2f} vs {b.latency_median_ms:.2f} ms; learner RSS "
                      f"{n.learner_rss_kb / 1024:.1f} vs {b.learner_rss_kb / 1024:.1f} MB", flush=True)
            _, table_bytes = memory(count, grid.num_states, "shared")
            status_bytes = (1 + count) * 2 * grid.num_states * grid.num_actions * 8     # Q and F of each entry
            results.append((count, pairs, table_bytes, status_bytes))
    print(f"\nmap {grid.name} ({grid.num_states} states), {args.episodes} episodes, ranges over {args.repeats} "
          f"pairs; CPU in ms per step, memory in MB")
    print(f"{'teachers':>8} {'steps/s':>13} {'bare':>13} {'ratio':>11} {'learner_cpu':>13} {'bare_cpu':>13} "
          f"{'extra_cpu':>13} {'rss':>11} {'bare_rss':>11} {'extra_rss':>11} {'tables':>8} {'status':>8}")
    for count, pairs, table_bytes, status_bytes in results:
        nodes, bare = [p["nodes"] for p in pairs], [p["bare"] for p in pairs]
        cpu_n = [r.cpu_per_step_ms["learner"] for r in nodes]
        cpu_b = [r.cpu_per_step_ms["learner"] for r in bare]
        rss_n = [r.learner_rss_kb / 1024 for r in nodes]
        rss_b = [r.learner_rss_kb / 1024 for r in bare]
        print(f"{count:8d} {spread([r.rate for r in nodes], 1):>13} {spread([r.rate for r in bare], 1):>13} "
              f"{spread([n.rate / b.rate for n, b in zip(nodes, bare)]):>11} {spread(cpu_n, 3):>13} "
              f"{spread(cpu_b, 3):>13} {spread([n - b for n, b in zip(cpu_n, cpu_b)], 3):>13} "
              f"{spread(rss_n, 1):>11} {spread(rss_b, 1):>11} {spread([n - b for n, b in zip(rss_n, rss_b)], 1):>11} "
              f"{table_bytes / 2 ** 20:8.3f} {status_bytes / 2 ** 20:8.3f}")
    print("ratio = session steps/s over the bare graph's in the same pair; extra = session minus bare; tables = "
          "Q_g, F_g and the present teachers' tables (q_init shared); status = the tables one LearnerStatus carries")
    return 0


if __name__ == "__main__":
    sys.exit(main())
