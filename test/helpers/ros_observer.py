"""A test's own view of the /mtaps topics: the session's observer node in a child process of its own on the
test's DDS domain, appending what it saw to a JSON-lines file that the test reads (the same fields as
SessionLog). Append-only, and read from where the last read stopped: rewriting and re-parsing the whole log
(statuses carry every table) every 50 ms cost more CPU than the session under test as it grew.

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

WRITE_PERIOD_S = 0.05


class ObservedLog:
    """SessionLog's lists and latest status, and the publishers each subscription is matched with, as read
    so far from the observer's file: each access reads only the lines appended since the last."""

    LISTS = ("transitions", "feedback", "events", "statuses")

    def __init__(self, path):
        self.path = Path(path)
        self.offset = 0
        self.seen = {name: [] for name in self.LISTS}
        self.seen["matched"] = {}

    def read(self):
        with open(self.path, "rb") as stream:
            stream.seek(self.offset)
            text = stream.read()
        complete = text[:text.rfind(b"\n") + 1]            # a line being written is read next time
        self.offset += len(complete)
        for line in complete.splitlines():
            name, value = json.loads(line)
            if name == "matched":
                self.seen["matched"] = value
            else:
                self.seen[name].append(value)

    def __getattr__(self, name):
        if name in self.LISTS:
            self.read()
            return list(self.seen[name])
        if name == "matched":       # topic -> publishers matched to the observer's subscription on it
            self.read()
            return dict(self.seen["matched"])
        raise AttributeError(name)

    @property
    def status(self):
        statuses = self.statuses
        return statuses[-1] if statuses else None


@contextlib.contextmanager
def observing(ros_env, tmp_dir=None):
    out = Path(tmp_dir or ros_env["ROS_LOG_DIR"]) / "observed.jsonl"
    child = subprocess.Popen([sys.executable, __file__, out], env=ros_env, stdin=subprocess.DEVNULL,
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
    from mtaps_ros.nodes import dds_profile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtaps_ros.nodes.runtime import StopRequest
    from mtaps_ros.nodes.observer import SessionObserver
    from mtaps_ros.cli.session import SessionLog

    dds_profile.apply()
    rclpy.init()
    stop = StopRequest()
    log = SessionLog(episodes=10 ** 6)
    node = SessionObserver(log)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    written = dict.fromkeys(ObservedLog.LISTS, 0)
    matched_written, next_write = None, 0.0
    with open(out, "a") as stream:
        while not stop.requested:
            executor.spin_once(timeout_sec=WRITE_PERIOD_S)
            node.drain()
            if time.monotonic() < next_write:
                continue
            for name in ObservedLog.LISTS:
                rows = getattr(log, name)
                stream.writelines(json.dumps([name, row]) + "\n" for row in rows[written[name]:])
                written[name] = len(rows)
            matched = {sub.topic_name: sub.get_publisher_count() for sub in node.subscriptions}
            if matched != matched_written:
                stream.write(json.dumps(["matched", matched]) + "\n")
                matched_written = matched
            stream.flush()
            next_write = time.monotonic() + WRITE_PERIOD_S
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main(sys.argv[1])
