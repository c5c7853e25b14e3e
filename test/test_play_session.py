"""Real sessions: `mtaps session --record` gives a bag holding what the session saw (rosbags agrees), and
exact replay: a fresh learner fed the recorded session's EnvInfo, teacher events, transitions and feedback
by `mtaps play` reproduces the recorded LearnerStatus tables exactly."""
import json

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from conftest import ROOT, wait_for
from test_recover import MTAPS

from mtaps_ros.bag.qos import TOPICS as DESIGN_TOPICS
from mtaps_ros.bag.reader import BagReader

CONFIG = ROOT / "config" / "sessions" / "demo.yaml"
TEACHERS = ("biased_right", "biased_left")
STATUS = "/mtaps/learner/status"


def record_session(processes, bag, *extra):
    session = processes.start(MTAPS, "session", CONFIG, "--record", bag, "--timeout", "120", *extra, name="session")
    assert session.wait(180) == 0, session.log_path.read_text()
    return session


def tables(status):
    """Everything a LearnerStatus says about the learner, without its header stamp."""
    return (status.episode, list(status.global_q), list(status.global_f),
            [(t.teacher_id, list(t.q), list(t.f), t.feedback_count) for t in status.teachers],
            list(status.merged_teacher_ids), list(status.merged_weights),
            status.rejected_feedback, status.rejected_transitions, status.rejected_events)


def test_a_recorded_session_holds_what_the_session_saw(processes, tmp_path):
    bag = tmp_path / "demo"
    record_session(processes, bag, "--json", tmp_path / "seen.json")
    seen = json.loads((tmp_path / "seen.json").read_text())
    messages = list(BagReader(bag).messages())
    by_topic = {}
    for message in messages:
        by_topic.setdefault(message.topic, []).append(message.message)
    assert set(DESIGN_TOPICS) <= set(by_topic)                  # every topic of the contract has messages
    assert {f"/mtaps/teachers/{t}/alive" for t in TEACHERS} <= set(BagReader(bag).topics())
    transition_fields = ("episode", "step", "state", "action", "reward", "next_state", "done", "truncated")
    assert [tuple(getattr(t, k) for k in transition_fields) for t in by_topic["/mtaps/transition"]] == \
        [tuple(t[k] for k in transition_fields) for t in seen["transitions"]]
    feedback_fields = ("teacher_id", "episode", "step", "state", "action", "value")
    assert sorted(tuple(getattr(f, k) for k in feedback_fields) for f in by_topic["/mtaps/feedback"]) == \
        sorted(tuple(f[k] for k in feedback_fields) for f in seen["feedback"])
    assert [s.episode for s in by_topic[STATUS]] == [s["episode"] for s in seen["statuses"]]
    assert len(by_topic["/mtaps/action"]) >= len(seen["transitions"])
    for topic in by_topic:      # receive times: increasing per topic (across topics, within the executor's lag)
        times = [m.log_time_ns for m in messages if m.topic == topic]
        assert times == sorted(times), topic
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype)) == len(messages)
        for connection in reader.connections:
            assert reader.typestore.hash_rihs01(connection.msgtype) == connection.digest


def test_a_fresh_learner_fed_a_recorded_session_reproduces_its_tables(processes, tmp_path):
    recorded = tmp_path / "recorded"
    record_session(processes, recorded)
    fresh = tmp_path / "fresh"
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={fresh}", "-p", "topic_prefix:=/mtaps/learner")
    wait_for(lambda: "recording /mtaps/learner/* into" in recorder.log_path.read_text(), 30, message="the recorder")
    learner = processes.node("learner_node", "--ros-args", "--params-file", CONFIG, "-p", "authentication:=false",
                             "-p", f"wait_for_teachers:=[{', '.join(TEACHERS)}]", "-p", "wait_for_subscribers:=1")
    # Following the learner, each reply waits for the learner's Action: on recorded timing alone a learner
    # slowed by a loaded machine got Feedback for steps it had not taken yet, refused it and went its own way.
    player = processes.start(MTAPS, "play", recorded, "--follow-learner", "--wait", "20", name="play")
    assert player.wait(120) == 0, player.log_path.read_text()
    assert "did not ask" not in player.log_path.read_text()
    want = [tables(m.message) for m in BagReader(recorded).messages([STATUS])]

    def fresh_statuses():
        return [tables(m.message) for m in BagReader(fresh).messages([STATUS])]
    wait_for(lambda: len(fresh_statuses()) >= len(want), 30, message="the fresh learner's statuses")
    processes.stop(learner)
    processes.stop(recorder)
    assert fresh_statuses()[:len(want)] == want
    assert want[-1][0] == 20 and want[-1][4] == list(TEACHERS)      # the whole session, both teachers merged
