"""`mtaps recover`: a recorder killed with kill -9 mid-session gives back, after recovery, every message it
received up to its last flush (compared with what the publisher says it sent), and files cut anywhere give
back every whole message, as a bag rosbags reads."""
import signal
import sys
import time

import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from conftest import VENV, wait_for
from test_bag_io import sample_messages, write_sample
from test_recorder import PUBLISHER

from mtaps_ros.bag.reader import BagReader
from mtaps_ros.bag.writer import BagWriter

MTAPS = VENV / "bin" / "mtaps"


def run_recover(processes, bag):
    proc = processes.start(MTAPS, "recover", bag, name="recover")
    assert proc.wait(60) == 0, proc.log_path.read_text()
    return proc.log_path.read_text()


def rosbags_count(bag):
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)


def test_recorder_killed_mid_session_loses_nothing_before_its_last_flush(processes, tmp_path):
    bag = tmp_path / "killed"
    session = processes.start(sys.executable, PUBLISHER, "session", "--count", "100000", "--rate", "200",
                              name="publisher")
    wait_for(lambda: "SENT /mtaps/teacher_events" in session.log_path.read_text(), 30, message="session start")
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={bag}", "-p", "flush_period:=0.5")
    wait_for(lambda: "SENT /mtaps/action 600" in session.log_path.read_text(), 60, message="3 s of actions")
    killed_at = time.time_ns()
    processes.stop(recorder, signal.SIGKILL)
    processes.stop(session)
    assert not BagReader(bag).is_complete() and not (bag / "metadata.yaml").exists()

    report = run_recover(processes, bag)
    assert "repaired" in report and "/mtaps/action" in report
    got = [(m.topic, getattr(m.message, "step", 0)) for m in BagReader(bag).messages()]
    sent_times = {}
    for line in session.log_path.read_text().splitlines():
        if line.startswith("SENT "):
            _, topic, step, at = line.split()
            sent_times[(topic, int(step))] = int(at)
    actions = [step for topic, step in got if topic == "/mtaps/action"]
    assert {("/mtaps/env/info", 0), ("/mtaps/teacher_events", 0)} <= set(got)   # latched, sent before it started
    assert actions == list(range(actions[0], actions[-1] + 1))                  # no gap
    flushed_by = killed_at - 10**9                                              # flush period 0.5 s, margin 0.5 s
    should_have = [step for (topic, step), at in sent_times.items() if topic == "/mtaps/action"
                   and actions[0] <= step and at < flushed_by]
    assert should_have and set(should_have) <= set(actions)
    assert BagReader(bag).is_complete()
    assert rosbags_count(bag) == len(got)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(got)
    assert (bag / "killed_0.mcap.damaged").exists()


def test_a_file_cut_inside_a_message_recovers_every_message_before_it(processes, tmp_path):
    write_sample(tmp_path / "whole")
    whole = list(BagReader(tmp_path / "whole").messages(raw=True))
    data = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    for index in (5, len(whole) - 2):
        payload = whole[index].message
        assert data.count(payload) == 1
        bag = tmp_path / f"cut{index}"
        bag.mkdir()
        (bag / f"{bag.name}_0.mcap").write_bytes(data[: data.find(payload) + len(payload) // 2])
        report = run_recover(processes, bag)
        assert list(BagReader(bag).messages(raw=True)) == whole[:index]
        assert ("bytes of an incomplete record at the end (an uncompressed chunk cut after " in report
                and f"; its {index} whole messages kept, then one message on {whole[index].topic} cut)" in report)
        assert rosbags_count(bag) == index
        assert BagReader(bag).topics()["/mtaps/env/info"].type_hash.startswith("RIHS01_")


def test_a_whole_bag_is_left_alone(processes, tmp_path):
    write_sample(tmp_path / "whole")
    before = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    assert "nothing to repair" in run_recover(processes, tmp_path / "whole")
    assert (tmp_path / "whole" / "whole_0.mcap").read_bytes() == before
    assert rosbags_count(tmp_path / "whole") == len(sample_messages())


def test_a_missing_bag_is_refused_by_name(processes, tmp_path):
    proc = processes.start(MTAPS, "recover", tmp_path / "nope", name="recover")
    assert proc.wait(60) == 2
    assert "nope: no such bag" in proc.log_path.read_text()


def test_recovering_twice_keeps_both_damaged_files(processes, tmp_path):
    write_sample(tmp_path / "whole")
    data = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    bag = tmp_path / "twice"
    bag.mkdir()
    for attempt in (1, 2):
        (bag / "twice_0.mcap").write_bytes(data[: len(data) // 2 + attempt])
        (bag / "metadata.yaml").unlink(missing_ok=True)
        assert f"kept as {bag / 'twice_0.mcap.damaged'}{'' if attempt == 1 else '.2'}" in run_recover(processes, bag)
    assert (bag / "twice_0.mcap.damaged").read_bytes() == data[: len(data) // 2 + 1]
    assert (bag / "twice_0.mcap.damaged.2").read_bytes() == data[: len(data) // 2 + 2]


def test_a_file_cut_inside_a_compressed_chunk_keeps_what_decompresses(processes, tmp_path):
    """Without compression every whole message of the cut chunk is kept (test above); with zstd or lz4, the
    messages in the bytes that still decompress. A cut that leaves no message says so and exits 1."""
    for compression in ("zstd", "lz4"):
        with BagWriter(tmp_path / compression, compression=compression) as writer:
            writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Action")
            for step in range(2000):     # about 600 KB in one chunk: several compressed blocks
                writer.write_message("/mtaps/action", {"step": step, "present_teachers": ["t" * 250]}, 10**9 + step)
        data = (tmp_path / compression / f"{compression}_0.mcap").read_bytes()
        chunk, = BagReader(tmp_path / compression).summary().chunk_indexes
        chunk_start = chunk.chunk_start_offset
        bag = tmp_path / f"cut_{compression}"
        bag.mkdir()
        (bag / f"{bag.name}_0.mcap").write_bytes(data[: chunk_start + chunk.chunk_length // 2])
        report = run_recover(processes, bag)
        steps = [m.message.step for m in BagReader(bag).messages()]
        assert steps and steps == list(range(len(steps))) and len(steps) < 2000
        assert f"a {compression} chunk cut after" in report and f"its {len(steps)} whole messages kept" in report
        nothing = tmp_path / f"nothing_{compression}"
        nothing.mkdir()
        (nothing / f"{nothing.name}_0.mcap").write_bytes(data[: chunk_start + 40])
        proc = processes.start(MTAPS, "recover", nothing, name="recover")
        assert proc.wait(60) == 1
        assert "nothing recovered: no whole message before the cut" in proc.log_path.read_text()
