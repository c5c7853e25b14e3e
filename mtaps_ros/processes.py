"""Starting and ending child processes, as the tests, the benchmarks and `mtaps session` handle what they start:
each in a session of its own with its output in a log file, and ended by its pid: a signal first (SIGINT lets
a node leave, merge and save), SIGKILL if it is still there after a timeout."""
import os
import signal
import subprocess
from pathlib import Path

# How long a process that did not stop gets to write its stacks before SIGKILL (a process without a SIGUSR1
# handler ends at once).
STACKS_WAIT_S = 1.0


def start(argv, log_path: Path, mode: str = "w", stdin=subprocess.DEVNULL, **popen) -> subprocess.Popen:
    """`argv` as a child in a new session (a terminal's Ctrl-C reaches only its parent, which stops it by pid),
    stdout and stderr into `log_path` (opened with `mode`: "a" keeps a restarted process's earlier log)."""
    with open(log_path, mode) as log:
        return subprocess.Popen([str(arg) for arg in argv], stdin=stdin, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, **popen)


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> int | None:
    """Signal `proc` unless it ended already, wait up to `timeout`, then kill it; its return code."""
    if proc.poll() is None:
        os.kill(proc.pid, sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGUSR1)   # a node writes its threads' stacks to its log (nodes/runtime.py)
            try:
                proc.wait(STACKS_WAIT_S)
            except subprocess.TimeoutExpired:
                pass
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(5)
    return proc.returncode
