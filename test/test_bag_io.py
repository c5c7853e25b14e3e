"""BagWriter and BagReader against an independent reader (rosbags): a bag we write opens as a rosbag2
directory and as a bare .mcap, every type decodes to what was written, the type hashes are the ones rosbags
computes from the schema text, and metadata.yaml says exactly what the channels say."""
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from mtaps_ros.bag import qos, schema
from mtaps_ros.bag.qos import TOPICS as DESIGN_TOPICS
from mtaps_ros.bag.reader import BagReader, BagReadError
from mtaps_ros.bag.writer import BagExistsError, BagWriter

T0 = 1_700_000_000 * 10**9
STEP = qos.profile(depth=100)
EVENTS = qos.profile(durability="transient_local", depth=100)
ENV = qos.profile(durability="transient_local", depth=1)


def sample_messages():
    """(topic, type, qos, message dict) covering every mtaps_interfaces type, nested ones included."""
    header = {"stamp": {"sec": 3, "nanosec": 4}, "frame_id": "grid"}
    messages = [("/mtaps/env/info", "EnvInfo", ENV, {"header": header, "map_name": "env_a", "map_text": "S.\n.G",
                                                     "rows": 2, "cols": 2, "num_actions": 4, "max_moves": 40,
                                                     "gamma": 0.9, "true_q": [0.5 * i for i in range(16)]}),
                ("/mtaps/teacher_events", "TeacherEvent", EVENTS,
                 {"header": header, "teacher_id": "biased_right", "kind": 0, "episode": 0, "leave_episode": 20,
                  "description": "model: biased"})]
    for step in range(20):
        messages += [
            ("/mtaps/action", "Action", STEP, {"header": header, "episode": 1, "step": step, "state": step % 4,
                                               "action": step % 4, "present_teachers": ["biased_right"]}),
            ("/mtaps/feedback", "Feedback", STEP, {"header": header, "teacher_id": "biased_right", "episode": 1,
                                                   "step": step, "state": step % 4, "action": step % 4,
                                                   "value": (-1, 0, 1)[step % 3]}),
            ("/mtaps/transition", "Transition", STEP,
             {"header": header, "episode": 1, "step": step, "state": step % 4, "action": step % 4, "reward": -0.5,
              "next_state": (step + 1) % 4, "done": step == 19, "truncated": False,
              "feedback_from": ["biased_right"]})]
    messages.append(("/mtaps/learner/status", "LearnerStatus", qos.profile(depth=10),
                     {"header": header, "episode": 1, "num_states": 4, "num_actions": 4,
                      "global_q": [0.25] * 16, "global_f": [1.0] * 16,
                      "teachers": [{"teacher_id": "biased_right", "q": [0.5] * 16, "f": [-1.0] * 16,
                                    "feedback_count": 13}],
                      "merged_teacher_ids": ["random"], "merged_weights": [0.125], "rejected_feedback": 2}))
    return [(topic, f"mtaps_interfaces/msg/{name}", profile, message) for topic, name, profile, message in messages]


def write_sample(bag_dir):
    with BagWriter(bag_dir) as writer:
        for index, (topic, type_name, profile, message) in enumerate(sample_messages()):
            writer.add_topic(topic, type_name, [profile])
            writer.write_message(topic, message, T0 + index * 1000)
    return writer


@pytest.fixture
def sample_bag(tmp_path):
    write_sample(tmp_path / "sample")
    return tmp_path / "sample"


def expected_counts():
    counts = {}
    for topic, *_ in sample_messages():
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def as_dict(message, like):
    """The fields of a decoded message (ours or rosbags') that `like` names, recursively."""
    if isinstance(like, dict):
        return {key: as_dict(getattr(message, key), value) for key, value in like.items()}
    if isinstance(like, list):
        return [as_dict(item, sample) for item, sample in zip(message, like)] if like and isinstance(
            like[0], dict) else [item for item in message]
    return message


def test_rosbags_reads_the_directory_and_decodes_every_message(sample_bag):
    written = sample_messages()
    with AnyReader([sample_bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == expected_counts()
        decoded = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert len(decoded) == len(written)    # rosbags returns none, silently, when metadata.yaml disagrees
    for (topic, log_time, message), (want_topic, _, _, want) in zip(sorted(decoded, key=lambda m: m[1]), written):
        assert topic == want_topic
        assert as_dict(message, want) == want


def rosbags_messages(path):
    """(topic, log time, decoded message) of every message, as rosbags' AnyReader reads a bag directory or a
    bare .mcap (its indexed reader: it refuses unindexed files whose messages are out of log-time order)."""
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def test_rosbags_reads_the_bare_mcap(sample_bag, tmp_path):
    bare = tmp_path / "copied.mcap"
    shutil.copy(sample_bag / "sample_0.mcap", bare)
    messages = rosbags_messages(bare)
    assert [topic for topic, *_ in messages] == [topic for topic, *_ in sample_messages()]
    assert [as_dict(m, want) for (*_, m), (*_, want) in zip(messages, sample_messages())] == \
        [want for *_, want in sample_messages()]


def test_type_hashes_are_those_rosbags_computes_from_the_schema_text(sample_bag):
    with AnyReader([sample_bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection in reader.connections:
            assert connection.digest.startswith("RIHS01_")
            assert reader.typestore.hash_rihs01(connection.msgtype) == connection.digest


def test_metadata_yaml_agrees_exactly_with_the_channels(sample_bag):
    info = yaml.safe_load((sample_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["sample_0.mcap"]
    with open(sample_bag / "sample_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    listed = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(listed) == set(channels)
    for topic, entry in listed.items():
        channel, meta = channels[topic], entry["topic_metadata"]
        assert channel.message_encoding == meta["serialization_format"] == "cdr"
        assert summary.schemas[channel.schema_id].name == meta["type"]
        assert summary.schemas[channel.schema_id].encoding == "ros2msg"
        assert channel.metadata["offered_qos_profiles"] == meta["offered_qos_profiles"]
        assert channel.metadata["topic_type_hash"] == meta["type_description_hash"]
        assert summary.statistics.channel_message_counts[channel.id] == entry["message_count"]
    assert info["message_count"] == summary.statistics.message_count == len(sample_messages())
    assert info["starting_time"]["nanoseconds_since_epoch"] == summary.statistics.message_start_time
    statistics = summary.statistics
    assert info["duration"]["nanoseconds"] == statistics.message_end_time - statistics.message_start_time


def test_rosbag2_metadata_record_is_written_at_open_and_close(sample_bag):
    reader = BagReader(sample_bag)
    list(reader.records())
    names = [name for name, _ in reader.metadata_records]
    assert names == ["rosbag2", "rosbag2"]
    opened, closed = (yaml.safe_load(m["serialized_metadata"]) for _, m in reader.metadata_records)
    assert opened["message_count"] == 0
    on_disk = yaml.safe_load((sample_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert closed == on_disk


def test_schema_text_concatenates_dependencies_as_rosbag2_does():
    text = schema.msgdef_text("mtaps_interfaces/msg/LearnerStatus")
    parts = text.split("\n" + "=" * 80 + "\n")
    assert parts[0] == (schema.SOURCE_MSG_DIR / "LearnerStatus.msg").read_text()
    assert [p.split("\n", 1)[0] for p in parts[1:]] == [
        "MSG: mtaps_interfaces/TeacherTables", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert parts[3].split("\n", 1)[1] == (schema.msg_file("builtin_interfaces/msg/Time")).read_text()


def test_our_reader_round_trips_every_message_and_counts(sample_bag):
    reader = BagReader(sample_bag)
    assert reader.is_complete()
    got = list(reader.messages())
    assert [(m.topic, m.log_time_ns) for m in got] == \
        [(topic, T0 + i * 1000) for i, (topic, *_) in enumerate(sample_messages())]
    assert [as_dict(m.message, want) for m, (*_, want) in zip(got, sample_messages())] == \
        [want for *_, want in sample_messages()]
    assert {t: r.message_count for t, r in reader.topics().items()} == expected_counts()
    assert qos.load_profiles(reader.topics()["/mtaps/env/info"].offered_qos_profiles, "env") == [ENV]
    bare = list(BagReader(sample_bag / "sample_0.mcap").messages(topics=["/mtaps/feedback"], raw=True))
    assert len(bare) == 20 and all(isinstance(m.message, bytes) for m in bare)


def test_an_existing_bag_is_never_overwritten(sample_bag):
    before = (sample_bag / "sample_0.mcap").read_bytes()
    with pytest.raises(BagExistsError, match="already exists"):
        BagWriter(sample_bag)
    assert (sample_bag / "sample_0.mcap").read_bytes() == before


def test_bad_paths_and_log_times_are_refused_with_names(tmp_path):
    with pytest.raises(BagReadError, match="no such bag"):
        BagReader(tmp_path / "missing")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap")
    with pytest.raises(BagReadError, match="bad magic"):
        BagReader(tmp_path / "junk.mcap")
    with BagWriter(tmp_path / "zero") as writer:
        writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Action", [STEP])
        with pytest.raises(ValueError, match="log time must be > 0"):
            writer.write_message("/mtaps/action", {}, 0)
        with pytest.raises(ValueError, match="recorded as mtaps_interfaces/msg/Action"):
            writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Feedback")


KILLED_WRITER = """
import os, signal, sys, time
from mtaps_ros.bag.writer import BagWriter
writer = BagWriter(sys.argv[1], flush_interval_s=0.2)
writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Action")
for step in range(int(sys.argv[2])):
    writer.write_message("/mtaps/action", {"step": step}, 10**9 + step)
time.sleep(0.3)
writer.write_message("/mtaps/action", {"step": 999999}, 10**10)   # a write after the interval flushes
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_writer_keeps_everything_up_to_its_last_flush(tmp_path):
    result = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(tmp_path / "killed"), "3000"])
    assert result.returncode == -signal.SIGKILL
    reader = BagReader(tmp_path / "killed")
    assert not reader.is_complete()
    steps = [m.message.step for m in reader.messages()]
    assert steps == list(range(3000)) + [999999]
    assert reader.cut is not None and reader.cut.lost_bytes == 0


def test_a_truncated_file_yields_every_whole_message_before_the_cut(sample_bag, tmp_path):
    data = (sample_bag / "sample_0.mcap").read_bytes()
    whole = list(BagReader(sample_bag).messages(raw=True))
    cut_file = tmp_path / "cut.mcap"
    cut_file.write_bytes(data[: len(data) // 2])
    reader = BagReader(cut_file)
    got = list(reader.messages(raw=True))
    assert 0 < len(got) < len(whole) and got == whole[: len(got)]
    assert reader.cut.lost_bytes > 0 and reader.cut.offset + reader.cut.lost_bytes == len(data) // 2


def test_adapted_profile_is_what_every_offer_can_serve():
    volatile_offer = qos.profile(durability="volatile", depth=0, history="unknown")
    latched_offer = qos.profile(durability="transient_local", depth=0, history="unknown")
    lossy_offer = qos.profile(reliability="best_effort", depth=0, history="unknown")
    both = qos.adapted_profile([latched_offer, volatile_offer], 1000)
    assert (both["reliability"], both["durability"], both["history"], both["depth"]) == \
        ("reliable", "volatile", "keep_last", 1000)
    assert qos.adapted_profile([latched_offer], 5)["durability"] == "transient_local"
    assert qos.adapted_profile([latched_offer, lossy_offer], 5)["reliability"] == "best_effort"
    alive = qos.profile(lease_ns=10**9)
    assert qos.duration_ns(qos.adapted_profile([alive], 1)["liveliness_lease_duration"]) == 10**9
    assert qos.incompatibility(both, lossy_offer).startswith("it offers best_effort")
    assert qos.incompatibility(qos.adapted_profile([latched_offer], 1), volatile_offer).startswith("it offers volatile")
    assert qos.incompatibility(both, latched_offer) == ""


def test_bad_qos_text_is_refused_naming_where():
    with pytest.raises(qos.QosError, match="bag.mcap: /mtaps/x: offered_qos_profiles is not a list"):
        qos.load_profiles("history: keep_last", "bag.mcap: /mtaps/x")
    with pytest.raises(qos.QosError, match="here: bad QoS profile"):
        qos.load_profiles("- {history: sometimes}", "here")
    assert qos.load_profiles(qos.dump_profiles([ENV, STEP]), "x") == [ENV, STEP]



def test_the_committed_sample_session_opens_in_rosbags_both_ways(tmp_path):
    sample = Path(__file__).resolve().parent.parent / "bags" / "sample"
    ours = {topic: record.message_count for topic, record in BagReader(sample).topics().items()}
    assert all(ours[topic] > 0 for topic in DESIGN_TOPICS)
    with AnyReader([sample], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
        assert all(reader.typestore.hash_rihs01(c.msgtype) == c.digest for c in reader.connections)
    assert len(decoded) == sum(ours.values())
    bare = tmp_path / "sample.mcap"
    shutil.copy(sample / "sample_0.mcap", bare)
    assert len(rosbags_messages(bare)) == sum(ours.values())
