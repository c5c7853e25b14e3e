"""Every reader people use opens every kind of bag we make, with every message: a live `mtaps session
--record` bag, a headless `mtaps experiment --record` bag, the output of `mtaps recover` after a recorder was
killed with kill -9, and the committed bags/sample. The readers: rosbags at its current release (directory,
bare .mcap, and `rosbags-convert` round trips through sqlite3 and ROS 1), the `mcap` library's indexed reader in
log-time order, our `mtaps check` (as `mcap doctor --strict-message-order`), and Foxglove's
@mcap/core McapIndexedReader with @foxglove/rosmsg2-serialization when node is here
(tools/install_node_readers.sh installs them; the test says why when it skips)."""
import hashlib
import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from conftest import ROOT, VENV, wait_for
from test_recorder import PUBLISHER

from mtaps_ros.bag.check import check_bag
from mtaps_ros.bag.reader import BagReader, resolve_mcap

MTAPS = VENV / "bin" / "mtaps"
NODE_READER = ROOT / "build" / "node_readers" / "read_bag.mjs"


def digest(data):
    return hashlib.sha256(bytes(data)).hexdigest()


def ours(bag):
    return [(m.topic, m.log_time_ns, digest(m.message)) for m in BagReader(bag).messages(raw=True)]


def rosbags(path):
    """Every message through rosbags' AnyReader, each one deserialized."""
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        got = []
        for connection, log_time, raw in reader.messages():
            assert reader.deserialize(raw, connection.msgtype) is not None
            got.append((connection.topic, log_time, digest(raw)))
        return got


def rosbags_converted(bag, tmp_path):
    """rosbags-convert to a sqlite3 rosbag2, read back by rosbags."""
    converted = tmp_path / f"{Path(bag).name}_sqlite3"
    done = subprocess.run([VENV / "bin" / "rosbags-convert", "--src", bag, "--dst", converted,
                           "--dst-storage", "sqlite3"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert list(converted.glob("*.db3"))
    return rosbags(converted)


def rosbags_converted_to_ros1(bag, tmp_path):
    """rosbags-convert to a ROS 1 bag, read back and deserialized by rosbags: (topic, log time) only, as the
    bytes are ROS 1's serialization then."""
    converted = tmp_path / f"{Path(bag).name}.bag"
    done = subprocess.run([VENV / "bin" / "rosbags-convert", "--src", bag, "--dst", converted],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with AnyReader([converted]) as reader:
        return [(c.topic, t) for c, t, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None]


def mcap_indexed(path):
    """The `mcap` library's indexed reader (summary, chunk and message indexes), in log-time order, decoded."""
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        statistics = reader.get_summary().statistics.message_count
        got = [(channel.topic, message.log_time, digest(message.data))
               for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True)
               if decoded is not None]
    assert statistics == len(got)
    return got


def foxglove(path):
    done = subprocess.run(["node", NODE_READER, path], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert all(fields > 0 or topic.endswith("/alive") for topic, _, _, fields in result["messages"])
    assert result["statistics"] == len(result["messages"])
    return [(topic, int(log_time), sha) for topic, log_time, sha, _ in result["messages"]]


def in_time_order(messages):
    return all(a[1] <= b[1] for a, b in zip(messages, messages[1:]))


def assert_every_reader_reads_it_all(bag, tmp_path, foxglove_reader):
    """Each reader returns exactly our reader's messages (topic, log time, bytes), in log-time order."""
    check = check_bag(bag)
    assert check.problems == [], check.report()
    expected = ours(bag)
    assert expected and in_time_order(expected)
    assert check.data.messages == len(expected)
    bare = tmp_path / f"{Path(bag).name}_bare.mcap"
    shutil.copy(resolve_mcap(bag), bare)
    readers = {"rosbags directory": lambda: rosbags(bag), "rosbags bare .mcap": lambda: rosbags(bare),
               "rosbags-convert sqlite3": lambda: rosbags_converted(bag, tmp_path),
               "mcap indexed": lambda: mcap_indexed(bare)}
    if foxglove_reader is None:
        readers["foxglove"] = lambda: foxglove(bare)
    for name, read in readers.items():
        got = read()
        assert in_time_order(got), name
        assert sorted(got) == sorted(expected), name
    assert sorted(rosbags_converted_to_ros1(bag, tmp_path)) == sorted((topic, t) for topic, t, _ in expected)
    return readers


@pytest.fixture(scope="module")
def foxglove_reader():
    """None when Foxglove's reader runs here (installed on first use by tools/install_node_readers.sh), else
    the reason it cannot."""
    if not shutil.which("node") or not shutil.which("npm"):
        return "node or npm is not installed"
    if not NODE_READER.exists():
        done = subprocess.run([ROOT / "tools" / "install_node_readers.sh"], capture_output=True, text=True,
                              timeout=600)
        if done.returncode != 0:
            return f"tools/install_node_readers.sh failed: {done.stderr.strip()[-300:]}"
    return None


def test_foxglove_reader_runs_here(foxglove_reader):
    if foxglove_reader:
        pytest.skip(f"Foxglove's @mcap/core reader is not among the readers: {foxglove_reader}")
    assert NODE_READER.exists()


def test_every_reader_reads_the_committed_sample(tmp_path, foxglove_reader):
    assert_every_reader_reads_it_all(ROOT / "bags" / "sample", tmp_path, foxglove_reader)


def test_every_reader_reads_a_headless_bag(tmp_path, foxglove_reader):
    done = subprocess.run([MTAPS, "experiment", ROOT / "config" / "experiments" / "fig2a.yaml", "--trials", "2",
                           "--episodes", "12", "--out", tmp_path / "out", "--record", tmp_path / "bags", "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    for bag in sorted((tmp_path / "bags" / "dm_taps").iterdir()):
        assert_every_reader_reads_it_all(bag, tmp_path, foxglove_reader)


def test_every_reader_reads_a_live_session_bag(processes, tmp_path, foxglove_reader):
    session = processes.start(MTAPS, "session", ROOT / "config" / "sessions" / "demo.yaml", "--record",
                              tmp_path / "live", name="session")
    assert session.wait(180) == 0, session.log_path.read_text()
    assert_every_reader_reads_it_all(tmp_path / "live", tmp_path, foxglove_reader)


def test_every_reader_reads_a_recovered_bag_of_a_killed_recorder(processes, tmp_path, foxglove_reader):
    bag = tmp_path / "killed"
    session = processes.start(sys.executable, PUBLISHER, "session", "--count", "100000", "--rate", "300",
                              name="publisher")
    wait_for(lambda: "SENT /mtaps/teacher_events" in session.log_path.read_text(), 30, message="session start")
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={bag}")
    wait_for(lambda: "SENT /mtaps/action 900" in session.log_path.read_text(), 60, message="3 s of actions")
    processes.stop(recorder, signal.SIGKILL)
    processes.stop(session)
    assert check_bag(bag).problems       # not closed: no summary, no footer
    recover = processes.start(MTAPS, "recover", bag, name="recover")
    assert recover.wait(60) == 0, recover.log_path.read_text()
    assert_every_reader_reads_it_all(bag, tmp_path, foxglove_reader)
