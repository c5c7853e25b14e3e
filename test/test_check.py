"""`mtaps check` (bag/check.py), our equivalent of `mcap doctor --strict-message-order`: it passes the bags our
writer writes, compressed or not (and rosbags and the mcap indexed reader read them all), and fails, naming the problem, on each defect readers trip over: messages
out of log-time order, unindexed or unchunked files, statistics that disagree, a file never closed."""
import struct
import subprocess

import pytest
from mcap.writer import CompressionType, IndexType, Writer

from conftest import VENV
from test_bag_io import T0, sample_messages, write_sample
from test_readers import mcap_indexed, ours, rosbags

from mtaps_ros.bag import mcapfile
from mtaps_ros.bag.check import check_bag
from mtaps_ros.bag.reader import BagReader, resolve_mcap
from mtaps_ros.bag.writer import BagWriter

MTAPS = VENV / "bin" / "mtaps"


def write_with(bag_dir, compression="none", chunk_size=1 << 20, times=None):
    with BagWriter(bag_dir, compression=compression, chunk_size=chunk_size) as writer:
        for index, (topic, type_name, profile, message) in enumerate(sample_messages()):
            writer.add_topic(topic, type_name, [profile])
            writer.write_message(topic, message, times[index] if times else T0 + index * 1000)
    return writer


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_our_bags_pass_chunked_small_or_large_compressed_or_not(tmp_path, compression):
    for chunk_size in (1, 1 << 20):      # a chunk per message, and one chunk
        bag = tmp_path / f"{compression}{chunk_size}"
        write_with(bag, compression, chunk_size)
        check = check_bag(bag)
        assert check.problems == [], check.report()
        assert check.data.messages == len(sample_messages())
        assert len(check.data.chunks) == (len(sample_messages()) if chunk_size == 1 else 1)
        reader = BagReader(bag)
        assert len(list(reader.messages())) == len(sample_messages())
        assert set(reader.chunk_compressions) == {"" if compression == "none" else compression}
        assert sorted(rosbags(bag)) == sorted(ours(bag)) == sorted(mcap_indexed(resolve_mcap(bag)))


def test_messages_out_of_log_time_order_fail(tmp_path):
    times = [T0 + i * 1000 for i in range(len(sample_messages()))]
    times[12] = times[11] - 2_000_000      # a chunk per message: the step back crosses chunks
    writer = write_with(tmp_path / "unordered", chunk_size=1, times=times)
    assert writer.out_of_order == 1
    problems = check_bag(tmp_path / "unordered").problems
    assert len(problems) == 1 and "is less than the previous message's" in problems[0] and "2.000 ms" in problems[0]


def write_with_mcap_library(path, **options):
    with open(path, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE, **options)
        writer.start(profile="ros2")
        schema_id = writer.register_schema("std_msgs/msg/Empty", "ros2msg", b"")
        channel_id = writer.register_channel("/x", "cdr", schema_id)
        for index in range(5):
            writer.add_message(channel_id, T0 + index, b"\x00\x01\x00\x00\x00", T0 + index, index)
        writer.finish()


def test_unchunked_or_unindexed_files_fail(tmp_path):
    write_with_mcap_library(tmp_path / "flat.mcap", use_chunking=False)
    assert "5 messages outside chunks: indexed readers miss them" in check_bag(tmp_path / "flat.mcap").problems
    write_with_mcap_library(tmp_path / "noindex.mcap", index_types=IndexType.NONE)
    problems = check_bag(tmp_path / "noindex.mcap").problems
    assert any("no message index for channel 1" in p for p in problems)
    assert any("has no chunk index: indexed readers miss its messages" in p for p in problems)


def test_statistics_that_disagree_fail(tmp_path):
    write_sample(tmp_path / "stats")
    path = tmp_path / "stats" / "stats_0.mcap"
    data = bytearray(path.read_bytes())
    summary = BagReader(path).summary()
    at = next(o.group_start for o in summary.summary_offsets if o.group_opcode == 0x0B)   # Statistics
    struct.pack_into("<Q", data, at + mcapfile.RECORD_HEAD.size, len(sample_messages()) + 1)
    path.write_bytes(bytes(data))
    problems = check_bag(tmp_path / "stats").problems
    assert f"statistics: message_count is {len(sample_messages()) + 1}, the file holds {len(sample_messages())}" \
        in problems
    assert any(p.startswith("summary CRC") for p in problems)


def test_a_file_never_closed_fails_and_metadata_yaml_must_agree(tmp_path):
    write_sample(tmp_path / "whole")
    data = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    (tmp_path / "open.mcap").write_bytes(data[:len(data) // 2])
    assert any("cut at byte" in p for p in check_bag(tmp_path / "open.mcap").problems)
    metadata = tmp_path / "whole" / "metadata.yaml"
    metadata.write_text(metadata.read_text().replace("message_count: 20", "message_count: 19", 1))
    assert any("metadata.yaml: the message counts of" in p for p in check_bag(tmp_path / "whole").problems)


def test_the_command_exits_0_1_or_2(tmp_path):
    write_sample(tmp_path / "good")
    write_with_mcap_library(tmp_path / "flat.mcap", use_chunking=False)
    runs = [subprocess.run([MTAPS, "check", *paths], capture_output=True, text=True, timeout=60)
            for paths in ([tmp_path / "good"], [tmp_path / "good", tmp_path / "flat.mcap"], [tmp_path / "nope"])]
    assert [run.returncode for run in runs] == [0, 1, 2]
    assert "good: ok (63 messages in 1 chunks, indexed, in log-time order)" in runs[0].stdout
    assert "flat.mcap: 1 problems" in runs[1].stdout
    assert "nope: no such bag" in runs[2].stderr and "Traceback" not in runs[2].stderr
