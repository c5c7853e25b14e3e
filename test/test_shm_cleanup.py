"""The fixtures' Fast DDS shm clean-up removes what a killed process left and nothing a live one uses,
lock files included: deleting a live listener's `_el` lock lets another participant take its port over."""
import signal
from pathlib import Path

from conftest import ROOT, fastdds_shm_files, held_inodes_by_pid, remove_dead_shm_files, wait_for

CONFIG = ROOT / "config" / "sessions" / "demo.yaml"


def files_of(pid):
    """The shm files one process maps or holds a lock on (other tests' processes may run beside it)."""
    mapped = {Path(line.split()[-1]) for line in Path(f"/proc/{pid}/maps").read_text().splitlines()
              if "/dev/shm/fastrtps" in line or "/dev/shm/sem.fastrtps" in line}
    locked = held_inodes_by_pid().get(pid, set())
    return mapped | {path for path in fastdds_shm_files() if path.stat().st_ino in locked}


def test_cleanup_keeps_a_live_nodes_files_and_removes_a_killed_ones(processes):
    env = processes.node("env_node", "--ros-args", "--params-file", CONFIG, "-p", "authentication:=false")
    owned = wait_for(lambda: (lambda files: files if any(p.name.endswith("_el") for p in files) else None)(
        files_of(env.pid)), 30, message="env_node's shm files, a port lock among them")
    remove_dead_shm_files(set())
    assert owned <= fastdds_shm_files(), sorted(p.name for p in owned - fastdds_shm_files())
    processes.stop(env, sig=signal.SIGKILL)
    # files younger than SHM_SETUP_S are left for the next clean-up: poll until they are old enough
    wait_for(lambda: remove_dead_shm_files(set()) or not owned & fastdds_shm_files(), 10,
             message=f"the killed node's files to be removed: {sorted(p.name for p in owned & fastdds_shm_files())}")
