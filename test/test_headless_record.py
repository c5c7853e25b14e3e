"""`mtaps experiment --record`: one bag per (condition, trial) with the topics, types and QoS of a live
session, readable by an independent reader (rosbags) as a directory and as a bare .mcap, every type
decoded, type hashes accepted, on a synthetic clock; the message counts are the runner's steps."""
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from helpers.headless_bags import SMOKE, mtaps, recorded  # noqa: F401  (recorded: the module fixture)
from mtaps_ros.bag.headless import trial_bag_path
from mtaps_ros.bag.qos import TOPICS
from mtaps_ros.bag.qos import load_profiles
from mtaps_ros.bag.reader import BagReader
from mtaps_ros.core.gridworld import true_q


def read_with_rosbags(path):
    """({topic: type}, [(topic, log time, decoded)]) by rosbags' AnyReader, from a bag directory or a bare
    .mcap, type hashes checked (a bare .mcap gives rosbags no metadata.yaml, so no digests)."""
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection in reader.connections if path.is_dir() else ():
            assert reader.typestore.hash_rihs01(connection.msgtype) == connection.digest, connection.topic
        types = {c.topic: c.msgtype for c in reader.connections}
        return types, [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


@pytest.mark.parametrize("form", ["directory", "bare mcap"])
def test_rosbags_reads_every_bag_with_the_runners_counts(recorded, form):
    record_dir, config, results = recorded
    grid = config.load_grid()
    for name, result in results.items():
        teachers = len(config.conditions[name].teachers)
        for row, trial in enumerate(result.trial_ids):
            bag = trial_bag_path(record_dir, name, trial)
            types, messages = read_with_rosbags(bag if form == "directory" else bag / f"{bag.name}_0.mcap")
            assert types == {topic: type_name for topic, (type_name, _) in TOPICS.items()}
            counts = {topic: sum(t == topic for t, _, _ in messages) for topic in TOPICS}
            steps = int(result.steps[row].sum())
            assert counts["/mtaps/action"] == counts["/mtaps/transition"] == steps
            assert counts["/mtaps/feedback"] == steps         # one teacher present at a time, ABSTAIN included
            assert counts["/mtaps/learner/status"] == config.episodes
            assert counts["/mtaps/env/info"] == 1
            assert counts["/mtaps/teacher_events"] == (1 if teachers == 1 else 3)
            times = [t for _, t, _ in messages]
            assert times[0] >= 10**9 and all(a < b for a, b in zip(times, times[1:]))
            info = next(m for t, _, m in messages if t == "/mtaps/env/info")
            assert info.map_text == grid.text and info.max_moves == config.shared.max_moves
            np.testing.assert_array_equal(np.reshape(info.true_q, (grid.num_states, grid.num_actions)),
                                          true_q(grid, config.shared.gamma))
            rewards = np.bincount([m.episode for t, _, m in messages if t == "/mtaps/transition"],
                                  weights=[m.reward for t, _, m in messages if t == "/mtaps/transition"])
            np.testing.assert_array_equal(rewards, result.rewards[row])


def test_topics_offer_the_live_nodes_qos(recorded):
    from mtaps_ros.nodes import qos as live_qos   # the rclpy profiles every live publisher uses

    record_dir, _, _ = recorded
    recorded_topics = BagReader(trial_bag_path(record_dir, "dm_taps", 0)).topics()
    for topic, profile in live_qos.TOPICS.values():
        offered = recorded_topics[topic]
        assert offered.message_count > 0
        (stored,) = load_profiles(offered.offered_qos_profiles, topic)
        assert (stored["reliability"], stored["durability"], stored["history"], stored["depth"]) == (
            profile.reliability.name.lower(), profile.durability.name.lower(), profile.history.name.lower(),
            profile.depth), topic


def test_record_refuses_a_directory_with_bags(recorded, tmp_path):
    record_dir, _, _ = recorded
    done = mtaps("experiment", SMOKE, "--out", tmp_path / "out", "--record", record_dir, "--quiet", check=False)
    assert done.returncode == 2 and str(record_dir) in done.stderr and "Traceback" not in done.stderr
