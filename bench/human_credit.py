#!/usr/bin/env python3
"""Measure credit assignment for people: a scripted participant watches the human teacher's screen in a real
terminal (tmux), judges a move when it appears, and presses a key a human reaction delay later. The share of
presses whose Feedback (read back from the recorded bag) names the move that was judged is printed per pace.

Usage: .venv/bin/python bench/human_credit.py [--rates 2 0.5] [--delays 0.3 0.5 ... 1.5] [--presses 14]
                                              [--step-when tick judged]

Each pace runs in each `step_when` mode given: tick (a move every 1/rate s: the credit window decides) and
judged (a move stays until the person judged it, at most feedback_timeout 3 s), one after the other.

Real processes over DDS on a ROS_DOMAIN_ID of its own (LOCALHOST discovery): recorder, env_node (paced),
learner_node, and the human teacher in a private tmux server. The screen is polled every 20 ms, so a
scripted delay is the delay after the poll that first showed the move (up to about 30 ms after it was drawn)."""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
from helpers.tmux_participant import Tmux, participant, shown_move, wait_screen  # noqa: E402

EXE_DIR = Path(sys.prefix) / "lib" / "mtaps_ros"
CONFIG = """
/**:
  ros__parameters: {{map: env_b, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}}
env_node:
  ros__parameters: {{mode: paced, rate: {rate}, episodes: 100000, step_when: {step_when}, feedback_timeout: 3.0}}
learner_node:
  ros__parameters: {{algorithm: dm_taps, tau: 0.1, theta: 0.3}}
"""


def measure(rate, delays, presses, tmp, step_when="tick"):
    from mtaps_ros.bag.session import load_session
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "ros_log"), PYTHONUNBUFFERED="1")
    config, bag = tmp / f"paced_{rate}_{step_when}.yaml", tmp / f"bag_{rate}_{step_when}"
    config.write_text(CONFIG.format(rate=rate, step_when=step_when))
    ros_args = ["--ros-args", "--params-file", str(config)]
    procs = []

    def start(*argv):
        log = open(tmp / f"{Path(argv[0]).name}_{rate}_{step_when}.log", "w")
        procs.append(subprocess.Popen([str(a) for a in argv], env=env, stdin=subprocess.DEVNULL, stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True))
    pane = Tmux(tmp / f"tmux_{rate}_{step_when}.sock", env)
    try:
        start(EXE_DIR / "recorder", "--ros-args", "-p", f"output:={bag}")
        start(EXE_DIR / "env_node", *ros_args, "-p", "authentication:=false")
        start(EXE_DIR / "learner_node", *ros_args, "-p", "authentication:=false")
        pane.type(f"{EXE_DIR / 'human_teacher'} --ros-args -p teacher_id:=alice", "Enter")
        wait_screen(pane, shown_move, 60, "the first move on screen")
        time.sleep(2.0)       # past start-up: the first-press problem is measured by the tests, not here
        judged = participant(pane, delays, presses)
        time.sleep(1.0)
        pane.type_literally("q")
        time.sleep(2.0)
    finally:
        pane.close()
        for proc in reversed(procs):
            proc.send_signal(signal.SIGINT)
            proc.wait(15)
    feedback = [m for m in load_session(bag).feedback if m.teacher_id == "alice"]
    pressed = [m for m in feedback if not getattr(m, "retraction", False)]
    credited = [(m.episode, m.step) for m in pressed]
    hits = [move == got for (move, _, _), got in zip(judged, credited)]
    return judged, credited, hits


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rates", type=float, nargs="+", default=[2.0, 0.5], help="paces in moves/s (2 0.5)")
    parser.add_argument("--delays", type=float, nargs="+", default=[0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5],
                        help="reaction delays in s, used in turn (0.3 to 1.5 by 0.2)")
    parser.add_argument("--presses", type=int, default=14, help="presses per pace (14)")
    parser.add_argument("--step-when", nargs="+", default=["tick"], choices=("tick", "judged"),
                        help="env_node step_when modes to measure each pace in (tick)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for rate, step_when in ((rate, mode) for rate in args.rates for mode in args.step_when):
            judged, credited, hits = measure(rate, args.delays, args.presses, Path(tmp), step_when)
            print(f"rate {rate:g} Hz, step_when {step_when}: {sum(hits)} of {len(judged)} presses credited to the "
                  f"judged move ({len(credited)} Feedback received)")
            for ((move, delay, _), got, hit) in zip(judged, credited + [None] * len(judged), hits + [False] * len(judged)):
                print(f"  judged episode {move[0]} step {move[1]}, pressed {delay:.1f} s later: "
                      f"credited {got}{'' if hit else '  <- wrong'}")


if __name__ == "__main__":
    main()
