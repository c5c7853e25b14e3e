"""The fixtures' Fast DDS shm clean-up removes what a killed process left and nothing a live one uses,
lock files included: deleting a live listener's `_el` lock lets another participant take its port over."""
import signal

from conftest import ROOT, fastdds_shm_files, remove_dead_shm_files, wait_for

CONFIG = ROOT / "config" / "sessions" / "demo.yaml"


def test_cleanup_keeps_a_live_nodes_files_and_removes_a_killed_ones(processes):
    before = fastdds_shm_files()
    env = processes.node("env_node", "--ros-args", "--params-file", CONFIG)
    created = wait_for(lambda: {p for p in fastdds_shm_files() - before if p.name.endswith("_el")}
                       and fastdds_shm_files() - before, 30, message="env_node's shm files")
    assert any(p.name.endswith("_el") for p in created)
    remove_dead_shm_files(before)
    assert created <= fastdds_shm_files(), sorted(p.name for p in created - fastdds_shm_files())
    processes.stop(env, sig=signal.SIGKILL)
    assert created <= fastdds_shm_files(), "a kill -9 leaves the shm files behind"
    remove_dead_shm_files(before)
    assert not created & fastdds_shm_files(), sorted(p.name for p in created & fastdds_shm_files())
