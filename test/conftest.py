"""Shared fixtures: every test that starts ROS processes gets its own DDS domain, localhost-only discovery,
a temporary ROS_LOG_DIR, and processes that are cleaned up by pid, with the Fast DDS shm files they left."""
import fcntl
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
EXE_DIR = VENV / "lib" / "mtaps_ros"


@pytest.fixture
def ros_env(tmp_path):
    """An environment for child processes, with a ROS_DOMAIN_ID held by a lock file for this test alone."""
    ids = list(range(1, 101))
    random.shuffle(ids)
    for domain in ids:
        lock = open(f"/tmp/mtaps-test-domain-{domain}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        break
    else:
        pytest.fail("no free ROS_DOMAIN_ID")
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(log_dir), AMENT_PREFIX_PATH=str(VENV), PYTHONUNBUFFERED="1")
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    yield env
    lock.close()


class Processes:
    """Starts child processes and ends every one of them, by pid, when the test ends."""

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = log_dir
        self.children = []

    def start(self, *cmd, name=None, stdin=subprocess.DEVNULL, **kwargs):
        name = name or Path(str(cmd[0])).name
        log = open(self.log_dir / f"{name}-{len(self.children)}.log", "w")
        proc = subprocess.Popen([str(c) for c in cmd], env=kwargs.pop("env", self.env), stdin=stdin,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True, **kwargs)
        proc.log_path = Path(log.name)
        self.children.append(proc)
        return proc

    def node(self, exe, *args, **kwargs):
        """Start an installed executable from lib/mtaps_ros, as `ros2 run mtaps_ros EXE` would."""
        return self.start(EXE_DIR / exe, *args, name=exe, **kwargs)

    def stop(self, proc, sig=signal.SIGINT, timeout=10.0):
        if proc.poll() is None:
            os.kill(proc.pid, sig)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(5)
        return proc.returncode

    def stop_all(self):
        for proc in reversed(self.children):
            self.stop(proc, timeout=5.0)


def fastdds_shm_files():
    return set(Path("/dev/shm").glob("fastrtps_*")) | set(Path("/dev/shm").glob("sem.fastrtps_*"))


def shm_files_in_use():
    """Shared-memory files some live process still maps: those belong to somebody else's participant."""
    in_use = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            in_use.update(Path(line.split()[-1]) for line in maps.read_text().splitlines() if "/dev/shm/" in line)
        except OSError:
            continue
    return in_use


@pytest.fixture
def processes(ros_env, tmp_path):
    before = fastdds_shm_files()
    procs = Processes(ros_env, tmp_path)
    yield procs
    procs.stop_all()
    for leftover in fastdds_shm_files() - before - shm_files_in_use():
        leftover.unlink(missing_ok=True)


def wait_for(predicate, timeout, interval=0.05, message="condition"):
    """Poll `predicate` until it returns a truthy value, or fail the test after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout}s waiting for {message}")
