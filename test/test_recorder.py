"""The recorder as a real process over real DDS, fed by real publisher processes (test/scripts/bag_publisher.py):
it records what was published before it started (transient_local), every message after it matched, a
teacher and a topic that appear mid-session, closes cleanly on SIGINT and SIGTERM, and the bag opens in
rosbags with every message."""
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from conftest import EXE_DIR, wait_for
from mtaps_ros.bag import qos
from mtaps_ros.bag.qos import RECORDED as DESIGN_TOPICS   # the session topics and those beside them
from mtaps_ros.bag.reader import BagReader
from mtaps_ros.nodes.qos import LIVELINESS_LEASE_S

PUBLISHER = Path(__file__).parent / "scripts" / "bag_publisher.py"


def sent_messages(proc):
    """(topic, step) of every SENT line a bag_publisher process printed."""
    lines = proc.log_path.read_text().splitlines()
    return [(line.split()[1], int(line.split()[2])) for line in lines if line.startswith("SENT ")]


def is_done(proc):
    return proc.poll() is not None or "DONE" in proc.log_path.read_text()


def start_publisher(processes, *args):
    return processes.start(sys.executable, PUBLISHER, *args, name=f"publisher-{args[0]}")


def recorded(bag):
    """(topic, step) of every message in the bag, in order."""
    return [(m.topic, m.message.step if hasattr(m.message, "step") else 0) for m in BagReader(bag).messages()]


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_recorder_records_late_topics_and_latched_messages_and_closes_on_signal(processes, tmp_path, stop_signal):
    bag = tmp_path / "bags" / "session"
    session = start_publisher(processes, "session", "--count", "300", "--rate", "300", "--linger", "30")
    wait_for(lambda: "SENT /mtaps/teacher_events" in session.log_path.read_text(), 30, message="session start")
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={bag}", "-p", "poll_period:=0.1")
    wait_for(lambda: "SENT /mtaps/action 299" in session.log_path.read_text(), 60, message="the session's actions")
    teacher = start_publisher(processes, "teacher", "--count", "50", "--rate", "100")
    wait_for(lambda: is_done(teacher), 60, message="the late teacher")
    assert teacher.wait(30) == 0
    # the recorder's own log tells when it has everything: the last message is the teacher's 49th alive
    wait_for(lambda: "recording /mtaps/teachers/late_teacher/alive" in recorder.log_path.read_text(), 10,
             message="the recorder to pick up the alive topic")
    expected = sent_messages(session) + sent_messages(teacher)
    wait_for(lambda: bag.joinpath("session_0.mcap").stat().st_size > 0 and
             len(list(BagReader(bag).messages(raw=True))) >= len(expected), 10, message="every message on disk")
    assert processes.stop(recorder, stop_signal) == 0, recorder.log_path.read_text()

    reader = BagReader(bag)
    assert reader.is_complete()
    got = recorded(bag)
    assert sorted(got) == sorted(expected)    # latched ones from before it started, and nothing twice
    topics = reader.topics()
    assert set(topics) == set(DESIGN_TOPICS) | {"/mtaps/teachers/late_teacher/alive"}   # the contract's at once
    assert {t for t, r in topics.items() if r.message_count} == {
        "/mtaps/env/info", "/mtaps/teacher_events", "/mtaps/action", "/mtaps/feedback",
        "/mtaps/teachers/late_teacher/alive"}
    env_offer, = qos.load_profiles(topics["/mtaps/env/info"].offered_qos_profiles, "env")
    assert (env_offer["reliability"], env_offer["durability"]) == ("reliable", "transient_local")
    alive_offer, = qos.load_profiles(topics["/mtaps/teachers/late_teacher/alive"].offered_qos_profiles, "alive")
    assert qos.duration_ns(alive_offer["liveliness_lease_duration"]) == round(LIVELINESS_LEASE_S * 1e9)
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as rosbags:
        counts = {c.topic: c.msgcount for c in rosbags.connections}
        assert sum(1 for c, _, raw in rosbags.messages() if rosbags.deserialize(raw, c.msgtype)) == len(expected)
    assert counts["/mtaps/action"] == 300 and counts["/mtaps/feedback"] == 50


def test_recorder_refuses_an_existing_bag_and_explains_its_parameters(processes, tmp_path):
    (tmp_path / "taken").mkdir()
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={tmp_path / 'taken'}")
    assert recorder.wait(30) == 2
    assert "already exists" in recorder.log_path.read_text()
    assert list((tmp_path / "taken").iterdir()) == []
    help_text = subprocess.run([EXE_DIR / "recorder", "--help"], capture_output=True, text=True,
                               env=processes.env, timeout=30).stdout
    for name in ("output", "topic_prefix", "poll_period", "flush_period"):
        assert name in help_text


def test_the_reorder_window_releases_old_messages_in_receive_time_order():
    """In-process: what the recorder writes at each flush (nodes/recorder.py ReorderWindow)."""
    from mtaps_ros.nodes.recorder import ReorderWindow

    window = ReorderWindow(window_ns=100)
    for topic, received in (("/a", 10), ("/a", 50), ("/a", 180), ("/b", 20), ("/b", 60), ("/a", 60)):
        window.add(topic, b"", received, received)
    released = window.release(now_ns=200)          # received before 100
    assert [(topic, received) for received, _, topic, _ in released] == [("/a", 10), ("/b", 20), ("/a", 50),
                                                                         ("/b", 60), ("/a", 60)]
    assert window.release(now_ns=250) == []         # 180 is still inside the window
    assert [received for received, *_ in window.release()] == [180]   # closing: everything
