"""Ending a child process by its pid, as the tests, the benchmarks and `mtaps session` stop what they start:
a signal first (SIGINT lets a node leave, merge and save), SIGKILL if it is still there after a timeout."""
import os
import signal
import subprocess


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> int | None:
    """Signal `proc` unless it ended already, wait up to `timeout`, then kill it; its return code."""
    if proc.poll() is None:
        os.kill(proc.pid, sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(5)
    return proc.returncode
