#!/usr/bin/env python3
"""What the markers (/mtaps/markers) cost: one picture built (mtaps_ros/markers.py) and made a MarkerArray
(nodes/markers_ros.py) per map, in process; then a lockstep `mtaps session` of the demo config with the
learner's marker_period 0 (no markers) and 0.5 (the default), alternated, printing each run's stepping rate
(the session summary's steps/s) and the ratio of the medians.

Usage: .venv/bin/python bench/markers.py [--runs 3] [--pictures 200]"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MTAPS = Path(sys.prefix) / "bin" / "mtaps"
STEPPING = re.compile(r"stepping ([0-9.]+) steps/s")


def picture_cost(map_name, pictures):
    """Seconds per picture: build the dicts, and build plus convert to a MarkerArray (rclpy messages)."""
    from mtaps_ros.core.gridworld import load_map
    from mtaps_ros.markers import session_markers
    from mtaps_ros.nodes.markers_ros import to_message
    from builtin_interfaces.msg import Time

    grid = load_map(ROOT / "config" / "maps" / f"{map_name}.yaml")
    rng = np.random.default_rng(0)
    q = rng.normal(size=(grid.num_states, 4))
    teachers = {f"t{n}": rng.integers(-3, 4, size=q.shape).astype(float) for n in range(2)}
    start = time.perf_counter()
    for _ in range(pictures):
        described = session_markers(grid, grid.start, q, teachers, q, 1, 2)
    built = (time.perf_counter() - start) / pictures
    start = time.perf_counter()
    for _ in range(pictures):
        to_message(session_markers(grid, grid.start, q, teachers, q, 1, 2), Time())
    converted = (time.perf_counter() - start) / pictures
    return grid.num_states, len(described), built, converted


def session_rate(marker_period, tmp, run):
    config = tmp / f"demo_{marker_period}_{run}.yaml"
    text = (ROOT / "config" / "sessions" / "demo.yaml").read_text()
    config.write_text(text.replace("    algorithm: dm_taps\n", f"    algorithm: dm_taps\n    marker_period: {marker_period}\n", 1))
    env = dict(os.environ, ROS_DOMAIN_ID=str(170 + os.getpid() % 50), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "ros_log"))
    done = subprocess.run([MTAPS, "session", config], capture_output=True, text=True, env=env, timeout=300)
    if done.returncode != 0:
        raise SystemExit(f"mtaps session failed: {done.stderr[-500:]}")
    return float(STEPPING.search(done.stdout + done.stderr)[1])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3, help="sessions per marker_period (3)")
    parser.add_argument("--pictures", type=int, default=200, help="pictures per map in process (200)")
    args = parser.parse_args()
    for map_name in ("env_a", "env_b", "env_c", "env_d"):
        states, count, built, converted = picture_cost(map_name, args.pictures)
        print(f"{map_name}: {states} cells, {count} markers a picture: built {1000 * built:.2f} ms, "
              f"built and made a MarkerArray {1000 * converted:.2f} ms")
    rates = {0.0: [], 0.5: []}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            for period in rates:
                rates[period].append(session_rate(period, Path(tmp), run))
    for period, measured in rates.items():
        print(f"lockstep demo session, marker_period {period:g}: stepping "
              + ", ".join(f"{r:.0f}" for r in measured) + " steps/s")
    print(f"ratio of medians (markers on / off): {statistics.median(rates[0.5]) / statistics.median(rates[0.0]):.2f}")


if __name__ == "__main__":
    main()
