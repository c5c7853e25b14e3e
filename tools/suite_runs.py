#!/usr/bin/env python3
"""Run `make test` on fresh clones of a repository N times, idle or with CPU burners, and tabulate failures.

    python3 tools/suite_runs.py --runs 5                 # 5 fresh clones of HEAD, one after another
    python3 tools/suite_runs.py --runs 5 --burners 2     # the same with two busy-looping processes
    python3 tools/suite_runs.py --commit abc1234         # clones of that commit

A flaky suite keeps good work from landing, and a flake shows only over several runs on a fresh clone
(nothing installed, nothing cached but pip's). Each run clones the repository into a temporary folder,
runs `make test` there with a time limit, and keeps its log; the burners are started before each run and
stopped by pid after it. The table lists, per run, the outcome, the pytest summary line, the failing test
ids and the wall time."""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SUMMARY = re.compile(r"^=*\s*(\d+ (passed|failed).*) in [\d.]+s", re.MULTILINE)
FAILED = re.compile(r"^(?:FAILED|ERROR) (\S+)", re.MULTILINE)


def start_burners(count):
    """`count` processes that each keep one CPU busy, in their own process groups."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
            for _ in range(count)]


def stop(processes):
    for proc in processes:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()


# After a run's time is up: how long pytest may take to stop what its tests started.
TEARDOWN_S = 60.0


def one_run(repo, commit, work, index, timeout, burners):
    clone = work / f"clone-{index}"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    subprocess.run(["git", "-C", str(clone), "checkout", "-q", commit], check=True)
    log_path = work / f"run-{index}.log"
    burning = start_burners(burners)
    started = time.monotonic()
    try:
        with open(log_path, "w") as log:
            # SIGINT back at its default in make and pytest: a shell starting this tool in the background
            # (`... &`) has it ignored, and an ignored signal stays ignored across exec
            make = subprocess.Popen(["make", "test"], cwd=clone, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True,
                                    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
            try:
                code = make.wait(timeout)
            except subprocess.TimeoutExpired:
                # SIGINT first: pytest then tears its fixtures down, which stop the test's nodes by pid (they
                # run in sessions of their own, out of reach of a kill of this process group)
                os.killpg(make.pid, signal.SIGINT)
                try:
                    make.wait(TEARDOWN_S)
                except subprocess.TimeoutExpired:
                    os.killpg(make.pid, signal.SIGKILL)
                    make.wait()
                code = "timeout"
    finally:
        stop(burning)
    seconds = time.monotonic() - started
    text = log_path.read_text(errors="replace")
    summary = SUMMARY.findall(text)
    shutil.rmtree(clone, ignore_errors=True)
    return {"run": index, "exit": code, "summary": summary[-1][0] if summary else "no pytest summary",
            "failed": FAILED.findall(text), "seconds": seconds, "log": str(log_path)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repo", default=".", help="the repository to clone (default: this one)")
    parser.add_argument("--runs", type=int, default=5, help="fresh clones to test, one after another (5)")
    parser.add_argument("--burners", type=int, default=0, help="CPU-burning processes during each run (0)")
    parser.add_argument("--timeout", type=float, default=5400.0,
                        help="seconds a run may take (5400, as CI allows)")
    parser.add_argument("--keep", metavar="DIR", help="keep the logs in DIR (default: a temporary folder)")
    parser.add_argument("--commit", default="HEAD", help="the commit every run tests, resolved once at the start, "
                                                         "so that commits made meanwhile change nothing (HEAD)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.burners < 0 or args.timeout <= 0:
        parser.error("--runs must be at least 1, --burners at least 0, --timeout positive")
    repo = Path(args.repo).resolve()
    work = Path(args.keep or tempfile.mkdtemp(prefix="mtaps-suite-runs-"))
    work.mkdir(parents=True, exist_ok=True)
    resolved = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", "--quiet",
                               f"{args.commit}^{{commit}}"], capture_output=True, text=True)
    if resolved.returncode != 0:
        parser.error(f"--commit {args.commit!r}: no such commit in {repo}")
    commit = resolved.stdout.strip()
    print(f"{args.runs} fresh clones of {repo} at {commit[:7]}, {args.burners} CPU burners; logs in {work}",
          flush=True)
    results = []
    for index in range(1, args.runs + 1):
        result = one_run(repo, commit, work, index, args.timeout, args.burners)
        results.append(result)
        print(f"run {index}: exit {result['exit']}, {result['summary']}, {result['seconds']:.0f} s"
              + (f"; failed: {', '.join(result['failed'])}" if result["failed"] else ""), flush=True)
    failing = [r for r in results if r["exit"] != 0]
    print(f"{len(failing)} of {len(results)} runs failed")
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
