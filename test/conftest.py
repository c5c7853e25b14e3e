"""Shared fixtures: every test that starts ROS processes gets its own DDS domain, localhost-only discovery,
a temporary ROS_LOG_DIR, and processes that are cleaned up by pid, with the Fast DDS shm files they left."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mtaps_ros import domains
from mtaps_ros.processes import start as start_process, stop as stop_process
from mtaps_ros.wheels import child_environment

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
EXE_DIR = VENV / "lib" / "mtaps_ros"


@pytest.fixture
def ros_env(tmp_path):
    """An environment for child processes, with a ROS_DOMAIN_ID held by a lock file for this test alone."""
    held = domains.hold_any()
    if held is None:
        pytest.fail("no free ROS_DOMAIN_ID")
    domain, lock = held
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    yield child_environment(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                            ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED="1")
    lock.close()


class Processes:
    """Starts child processes and ends every one of them, by pid, when the test ends."""

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = log_dir
        self.children = []

    def start(self, *cmd, name=None, stdin=subprocess.DEVNULL, **kwargs):
        name = name or Path(str(cmd[0])).name
        log_path = self.log_dir / f"{name}-{len(self.children)}.log"
        proc = start_process(cmd, log_path, stdin=stdin, env=kwargs.pop("env", self.env), **kwargs)
        proc.log_path = log_path
        self.children.append(proc)
        return proc

    def start_ready(self, *cmd, name=None, timeout=60.0, **kwargs):
        """Start a process that prints `ready` once its endpoints exist, and wait for that: started under
        load, such a process (a rogue) could take longer to come up than the session it acts on takes to run,
        and then it did nothing."""
        proc = self.start(*cmd, name=name, **kwargs)
        wait_for(lambda: "ready" in proc.log_path.read_text().split(), timeout, message=f"{name or cmd[0]} ready")
        return proc

    def node(self, exe, *args, **kwargs):
        """Start an installed executable from lib/mtaps_ros, as `ros2 run mtaps_ros EXE` would."""
        return self.start(EXE_DIR / exe, *args, name=exe, **kwargs)

    def stop(self, proc, sig=signal.SIGINT, timeout=10.0):
        return stop_process(proc, sig, timeout)

    def stop_all(self):
        for proc in reversed(self.children):
            self.stop(proc, timeout=5.0)


def fastdds_shm_files():
    return set(Path("/dev/shm").glob("fastrtps_*")) | set(Path("/dev/shm").glob("sem.fastrtps_*"))


def shm_group(path):
    """The Fast DDS segment or port a shm file belongs to: `fastrtps_X`, its lock file `fastrtps_X_el` and its
    semaphore `sem.fastrtps_X_mutex` are one group, alive while any of them is in use."""
    name = path.name.removeprefix("sem.")
    for suffix in ("_el", "_sl", "_mutex"):
        name = name.removesuffix(suffix)
    return name


def held_inodes_by_pid():
    """{pid: inodes it holds a lock on}, from /proc/locks (`N: FLOCK ADVISORY WRITE PID MAJ:MIN:INODE START END`,
    waiters marked `->`)."""
    held = {}
    for line in Path("/proc/locks").read_text().splitlines():
        fields = line.replace("->", "").split()
        if len(fields) >= 6 and fields[5].count(":") == 2 and fields[4].isdigit():
            held.setdefault(int(fields[4]), set()).add(int(fields[5].rsplit(":", 1)[1]))
    return held


def shm_groups_in_use():
    """Groups of which some live process maps a file or holds a file's lock. A port's `_el` file is never
    mapped, only flock'ed by its listener: deleting it while the listener lives lets the next participant
    take the port over, and the listener stops receiving (a subscriber that goes silent after a few messages)."""
    in_use = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            in_use.update(shm_group(Path(line.split()[-1])) for line in maps.read_text().splitlines()
                          if "/dev/shm/" in line)
        except OSError:
            continue
    locked = set().union(*held_inodes_by_pid().values())
    for path in fastdds_shm_files():
        try:
            if path.stat().st_ino in locked:
                in_use.add(shm_group(path))
        except OSError:
            continue
    return in_use


# A participant creates a file, then maps or locks it: a younger file may be one being set up by another run.
SHM_SETUP_S = 1.0


def remove_dead_shm_files(before):
    """Remove the Fast DDS shm files created since `before` whose group no live process uses (what processes
    killed by a signal leave behind)."""
    in_use = shm_groups_in_use()
    settled = time.time() - SHM_SETUP_S
    for leftover in fastdds_shm_files() - before:
        try:
            if shm_group(leftover) not in in_use and leftover.stat().st_ctime < settled:
                leftover.unlink()
        except OSError:
            continue


@pytest.fixture
def processes(ros_env, tmp_path):
    before = fastdds_shm_files()
    procs = Processes(ros_env, tmp_path)
    yield procs
    procs.stop_all()
    remove_dead_shm_files(before)


# The last lines of each process's log shown with a failed test: a flake seen once in a fresh-clone run is
# then diagnosable from that run's output, after its temporary folders are gone.
FAILED_LOG_LINES = 40


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    procs = item.funcargs.get("processes") if report.when == "call" and report.failed else None
    for proc in procs.children if isinstance(procs, Processes) else ():
        lines = proc.log_path.read_text(errors="replace").splitlines() if proc.log_path.exists() else []
        lines += [f"(maps a Fast DDS shm file since deleted: {name})" for name in deleted_shm_mappings(proc.pid)]
        report.sections.append((f"last {FAILED_LOG_LINES} lines of {proc.log_path.name}",
                                "\n".join(lines[-FAILED_LOG_LINES:])))


def deleted_shm_mappings(pid):
    """The /dev/shm files a live process still maps after they were deleted: a writer that writes into a port
    its reader no longer listens on (nodes/presence.py, deafness after a stall) shows here."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text().splitlines()
    except OSError:
        return []
    return sorted({line.split()[-2] for line in maps if "/dev/shm/" in line and line.endswith("(deleted)")})


def wait_for(predicate, timeout, interval=0.05, message="condition"):
    """Poll `predicate` until it returns a truthy value, or fail the test after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout}s waiting for {message}")
