"""A session that is itself stopped (Ctrl-C or SIGTERM) still stops every node it started, by pid."""
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import ROOT, VENV, wait_for


def processes_naming(text):
    """Pids of live processes whose command line contains `text` (our unique config path)."""
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text in cmdline.read_bytes().decode(errors="replace"):
                pids.append(int(cmdline.parent.name))
        except OSError:
            continue
    return pids


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_stopped_session_stops_its_nodes(tmp_path, ros_env, sig):
    config = tmp_path / f"long-{sig.name}.yaml"
    demo = (ROOT / "config" / "sessions" / "demo.yaml").read_text()
    config.write_text(demo.replace("episodes: 20", "episodes: 5000"))
    session = subprocess.Popen([VENV / "bin" / "mtaps", "session", config], env=ros_env, stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # env_node, two teachers and the learner, besides the session itself
        wait_for(lambda: len(processes_naming(str(config))) >= 5, 30, message="the session's nodes")
        time.sleep(1.0)
        session.send_signal(sig)
        output, _ = session.communicate(timeout=30)
        assert session.returncode == 1
        assert "interrupted" in output
        assert "Traceback" not in output
        wait_for(lambda: not processes_naming(str(config)), 10, message="every node to end")
    finally:
        if session.poll() is None:
            session.kill()
        for pid in processes_naming(str(config)):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
