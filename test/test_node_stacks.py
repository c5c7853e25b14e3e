"""A node that does not stop can say where it is: SIGUSR1 writes its threads' Python stacks to its log and it
goes on (nodes/runtime.py), and processes.stop sends SIGUSR1 before it kills a process that did not end on
its signal, so the log of a hang in a test or under `mtaps session` holds the stacks."""
import os
import signal
import sys

from conftest import wait_for
from helpers.ros_observer import observing
from mtaps_ros import processes

TRUSTED = ("-p", "authentication:=false")


def test_sigusr1_writes_a_running_nodes_stacks_and_it_goes_on(ros_env, processes):
    with observing(ros_env) as log:
        env = processes.node("env_node", "--ros-args", *TRUSTED)
        wait_for(lambda: log.matched.get("/mtaps/transition", 0) >= 1, 60, message="env_node up")
        os.kill(env.pid, signal.SIGUSR1)
        # faulthandler writes a stack frame by frame: the frame of runtime.run is among the last ones
        wait_for(lambda: "runtime.py" in env.log_path.read_text(), 10, message="the stacks in the log")
        assert "most recent call first" in env.log_path.read_text() and env.poll() is None
        assert processes.stop(env) == 0


def test_stop_asks_a_process_that_ignores_its_signal_for_its_stacks_then_kills_it(tmp_path):
    script = ("import faulthandler, signal, time\n"
              "faulthandler.register(signal.SIGUSR1, all_threads=True)\n"
              "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
              "print('ready', flush=True)\n"
              "def stuck():\n    time.sleep(60)\n"
              "stuck()\n")
    log_path = tmp_path / "stuck.log"
    proc = processes.start([sys.executable, "-c", script], log_path)
    wait_for(lambda: "ready" in log_path.read_text(), 30, message="the stuck process")
    assert processes.stop(proc, timeout=1.0) == -signal.SIGKILL
    assert "in stuck" in log_path.read_text()
