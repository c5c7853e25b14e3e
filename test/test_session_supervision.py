"""`mtaps session` supervises its nodes (real processes, kill -9 by pid): a dead teacher goes down the LOST path
and the session goes on; a dead recorder is restarted into the next bag part and its own part repaired; a dead
learner or env is restarted once, and a session that does not resume stops with one clear line, exit 1 and
the tables saved; a full disk stops the recording, not the session."""
import os
import shutil
import signal
import subprocess

import pytest

from conftest import VENV, wait_for
from mtaps_ros.bag.reader import BagReader
from helpers.ros_observer import observing
from test_session_signals import processes_naming

CONFIG = """
/**:
  ros__parameters: {{map: env_a, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}}
env_node:
  ros__parameters: {{mode: paced, rate: {rate}}}
learner_node:
  ros__parameters: {{tables_file: {tables}}}
alice:
  ros__parameters: {{model: biased, prefer: right, likelihood: 0.9}}
bob:
  ros__parameters: {{model: biased, prefer: left, likelihood: 0.9}}
mtaps:
  ros__parameters: {{episodes: {episodes}, teachers: [alice, bob]}}
"""


def write_config(tmp_path, episodes=40, rate=40.0):
    config = tmp_path / "supervised.yaml"
    config.write_text(CONFIG.format(rate=rate, tables=tmp_path / "tables.npz", episodes=episodes))
    return config


def kill_9(unique, argument):
    """kill -9 the one process whose command line holds `unique` (this test's path) and `argument` (an
    executable's name, or the teacher's `__node:=ID`)."""
    def holds(pid):
        args = open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace").split("\0")
        return any(arg == argument or arg.endswith(f"/lib/mtaps_ros/{argument}") for arg in args)
    pids = [pid for pid in processes_naming(str(unique)) if holds(pid)]
    assert len(pids) == 1, pids
    os.kill(pids[0], signal.SIGKILL)


def run_session(tmp_path, ros_env, config, *extra, during=None, wrap=()):
    """Run `mtaps session CONFIG`, call `during(seen)` once it stepped into episode 3, return (code, stdout,
    stderr), and leave no process of it behind."""
    session = subprocess.Popen([*wrap, VENV / "bin" / "mtaps", "session", config, *extra], env=ros_env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with observing(ros_env, tmp_path) as seen:
            wait_for(lambda: seen.transitions and seen.transitions[-1]["episode"] >= 3 or session.poll() is not None,
                     60, message="episode 3")
            assert session.poll() is None, session.communicate()
            if during:
                during(seen)
            out, err = session.communicate(timeout=120)
        wait_for(lambda: not processes_naming(str(config)), 10, message="every node to end")
        return session.returncode, out, err
    finally:
        if session.poll() is None:
            session.kill()
            session.wait()
        for pid in processes_naming(str(config)):
            os.kill(pid, signal.SIGKILL)


def test_a_dead_teacher_is_lost_and_a_dead_recorder_goes_on_in_a_new_part(tmp_path, ros_env):
    config, bag = write_config(tmp_path, episodes=80), tmp_path / "bag"

    def kill_teacher_then_recorder(seen):
        kill_9(config, "__node:=alice")
        episode = seen.transitions[-1]["episode"]
        wait_for(lambda: seen.transitions[-1]["episode"] >= episode + 3, 30, message="3 more episodes")
        kill_9(bag, "recorder")

    code, out, err = run_session(tmp_path, ros_env, config, "--record", bag, during=kill_teacher_then_recorder)
    assert code == 0, out + err
    assert "Traceback" not in out + err
    assert "teacher alice died (killed by signal 9): the learner declares it LOST" in err
    assert f"the recorder of {bag} died (killed by signal 9): recording goes on into {bag}_part1" in err
    assert f"{bag}: repaired" in err
    # the learner declares it LOST, or, when it never matched alice's heartbeat, the session sends its LEAVE
    assert "alice: LOST at episode" in out or (
        "alice: LEAVE at episode" in out and "the session sent its LEAVE" in err)
    assert "bob: LEAVE at episode 80" in out
    first, second = BagReader(bag), BagReader(f"{bag}_part1")
    assert first.is_complete() and second.is_complete()
    episodes = [[m.message.episode for m in reader.messages(["/mtaps/transition"])] for reader in (first, second)]
    assert episodes[0] and episodes[1][-1] == 79 and max(episodes[0]) <= min(episodes[1]) + 1
    assert sum(1 for _ in second.messages(["/mtaps/env/info"])) == 1     # the new part can be scored alone


@pytest.mark.parametrize("node", ["learner_node", "env_node"])
def test_a_dead_env_or_learner_is_restarted_once_and_resumes_or_stops_clearly(tmp_path, ros_env, node):
    config = write_config(tmp_path, episodes=200)
    code, out, err = run_session(tmp_path, ros_env, config, during=lambda seen: kill_9(config, node))
    assert "Traceback" not in out + err
    assert f"{node} died (killed by signal 9) at episode" in err and "restarted once" in err
    if code == 0:       # it resumed: the session ran to its end
        assert f"{node} restarted: the session resumed at episode" in err and "200 episodes" in out
    else:               # it could not: one clear line, a non-zero exit, the learner's tables saved at the stop
        assert code == 1
        assert f"{node} was restarted but the session did not resume at episode" in err
        assert (tmp_path / "tables.npz").stat().st_size > 0


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("unshare"), reason="needs a tmpfs of its own (root)")
def test_a_full_disk_stops_the_recording_not_the_session(tmp_path, ros_env):
    """The bag goes to a 48 kB tmpfs mounted in a mount namespace of the session's own."""
    config, disk = write_config(tmp_path, episodes=40, rate=100.0), tmp_path / "disk"
    disk.mkdir()
    wrap = ["unshare", "-m", "--propagation", "private", "sh", "-c",
            f'mount -t tmpfs -o size=48k tmpfs "{disk}" && exec "$0" "$@"']
    code, out, err = run_session(tmp_path, ros_env, config, "--record", disk / "bag", wrap=wrap)
    assert code == 0, out + err
    assert f"recording stopped: the disk of {disk / 'bag'} is full" in err
    assert "40 episodes" in out
    assert sum("recording stopped" in line for line in err.splitlines()) == 1


def test_only_a_transition_stamped_after_the_restart_shows_that_the_session_resumed(tmp_path):
    """The dead env's last Transitions can reach the log after its restart: they are not the resumption (the
    session then never stopped while the new env, at episode 0, refused the learner's step)."""
    import sys
    import time
    from mtaps_ros.cli.session import Children, SessionLog, Supervisor
    children, log = Children(tmp_path), SessionLog(episodes=10)
    children.start("env_node", [sys.executable, "-c", "import time; time.sleep(60)"])
    supervisor = Supervisor(children, log, tmp_path / "session.yaml", None)
    row = dict(episode=3, step=3, state=1, action=1, reward=-0.5, next_state=2, done=False, truncated=False,
               feedback_from=[])
    try:
        log.add_transition(dict(row, step=2), time.time())
        supervisor.stepper_ended("env_node", -9)
        log.add_transition(row, time.time() - 1.0)          # sent by the dead env before it died
        supervisor.check_resumed()
        assert supervisor.resuming is not None and supervisor.problem is None
        log.add_transition(dict(row, step=4), time.time() + 1.0)
        supervisor.check_resumed()
        assert supervisor.resuming is None and "the session resumed at episode 3" in supervisor.notes[-1]
    finally:
        children.stop_all()
