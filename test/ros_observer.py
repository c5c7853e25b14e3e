"""A test's own view of the /mtaps topics: the session's observer node in a child process of its own on the
test's DDS domain, writing what it saw to a JSON file that the test reads (the same fields as SessionLog).

A child process, not a thread of pytest: with an observer participant inside the pytest process, other
subscribers (the human teacher) stopped receiving transitions after a few steps; as a separate process,
like every other node, it never happened."""
import contextlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import VENV

WRITE_PERIOD_S = 0.05


class ObservedLog:
    """SessionLog's lists and latest status, and the publishers each subscription is matched with, read from
    the observer's file on every access."""

    def __init__(self, path):
        self.path = Path(path)

    def data(self):
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}

    def __getattr__(self, name):
        if name in ("transitions", "feedback", "events", "statuses"):
            return self.data().get(name, [])
        if name == "matched":       # topic -> publishers matched to the observer's subscription on it
            return self.data().get(name, {})
        raise AttributeError(name)

    @property
    def status(self):
        statuses = self.statuses
        return statuses[-1] if statuses else None


@contextlib.contextmanager
def observing(ros_env, tmp_dir=None):
    out = Path(tmp_dir or ros_env["ROS_LOG_DIR"]) / "observed.json"
    child = subprocess.Popen([VENV / "bin" / "python", __file__, out], env=ros_env, stdin=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while not out.exists() and child.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert out.exists(), "the observer process did not start"
        yield ObservedLog(out)
    finally:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def main(out):
    import mtaps_ros.nodes  # noqa: F401  (the DDS set-up of every mtaps process, before rclpy)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtaps_ros.nodes.runtime import StopRequest
    from mtaps_ros.nodes.observer import SessionObserver
    from mtaps_ros.session import SessionLog

    rclpy.init()
    stop = StopRequest()
    log = SessionLog(episodes=10 ** 6)
    node = SessionObserver(log)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    written, next_write = None, 0.0
    while not stop.requested:
        executor.spin_once(timeout_sec=WRITE_PERIOD_S)
        node.drain()
        if time.monotonic() >= next_write:
            matched = {sub.topic_name: sub.get_publisher_count() for sub in node.subscriptions}
            text = json.dumps({"transitions": log.transitions, "feedback": log.feedback, "events": log.events,
                               "statuses": log.statuses, "matched": matched})
            if text != written:
                partial = Path(f"{out}.partial")
                partial.write_text(text)
                partial.replace(out)
                written = text
            next_write = time.monotonic() + WRITE_PERIOD_S
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main(sys.argv[1])
