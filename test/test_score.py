"""`mtaps score` on bags of the headless runner: its numbers are the runner's own (rewards, Q-difference,
switch dips), its teacher counts are those an independent reader (rosbags) finds, and bad bags get a clear
error naming the file while a truncated one is scored up to the cut."""
import json
import re

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from helpers.headless_bags import mtaps, recorded  # noqa: F401  (recorded: the module fixture)
from mtaps_ros.bag.reader import BagReader
from mtaps_ros.bag.score import score_bags
from mtaps_ros.bag.session import BagError
from mtaps_ros.bag.writer import BagWriter
from mtaps_ros.core.metrics import dip_window, switch_dip, switch_episode
from mtaps_ros.core.learner import experienced_values, experienced_weight


def test_rewards_q_difference_and_dips_are_the_runners(recorded):
    record_dir, config, results = recorded
    for name, result in results.items():
        scores = score_bags([record_dir / name])["bags"]
        assert len(scores) == len(result.trial_ids)
        switch = switch_episode(config, config.episodes)
        for row, score in enumerate(scores):
            assert score["episode_reward"] == result.rewards[row].tolist()
            assert score["cumulative_reward"] == np.cumsum(result.rewards[row]).tolist()
            assert score["episode_steps"] == result.steps[row].tolist()
            assert score["q_difference"] == pytest.approx(result.q_diff[row].tolist(), rel=1e-12)
            if name == "single":           # one teacher from the start: no switch in this bag
                assert score["switches"] == []
                continue
            expected = switch_dip(result.rewards[row:row + 1], switch, dip_window(config.episodes))[0]
            assert score["switches"] == [{"episode": switch, "window": dip_window(config.episodes),
                                          "dip": pytest.approx(expected)}]


def rosbags_messages(bag, topic):
    """Every message of `topic`, decoded by rosbags (an independent reader)."""
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections)]


def test_teacher_counts_rates_agreement_and_weights(recorded):
    record_dir, config, results = recorded
    bag = record_dir / "dm_taps" / "trial_000"
    score = score_bags([bag])["bags"][0]
    feedback = rosbags_messages(bag, "/mtaps/feedback")
    info = rosbags_messages(bag, "/mtaps/env/info")[0]
    true_q = np.asarray(info.true_q).reshape(info.rows * info.cols, info.num_actions)
    optimal = true_q >= true_q.max(axis=1, keepdims=True) - 1e-9
    teachers = score["teachers"]
    assert set(teachers) == {"biased_right", "biased_left"}
    steps = results["dm_taps"].steps[0]
    switch = switch_episode(config, config.episodes)
    assert teachers["biased_right"]["steps_present"] == steps[:switch].sum()
    assert teachers["biased_left"]["steps_present"] == steps[switch:].sum()
    for teacher, stats in teachers.items():
        answers = [m for m in feedback if m.teacher_id == teacher]
        judged = [m for m in answers if m.value != 0]
        assert len(answers) == stats["steps_present"]           # lockstep: one answer (or ABSTAIN) a step
        assert stats["feedback_count"] == len(judged) > 0
        assert stats["positive"] == sum(m.value == 1 for m in judged)
        assert stats["negative"] == sum(m.value == -1 for m in judged)
        assert stats["rate"] == pytest.approx(len(judged) / len(answers))
        agreement = np.mean([(m.value > 0) == optimal[m.state, m.action] for m in judged])
        assert stats["agreement"] == pytest.approx(agreement)
    # w_n as DESIGN.md defines it (weight: experienced), from the teacher's F_n the learner published at the end
    # of its last episode and the transitions recorded before it left
    last = [m for m in rosbags_messages(bag, "/mtaps/learner/status") if m.episode == switch - 1][-1]
    tables = next(t for t in last.teachers if t.teacher_id == "biased_right")
    f = np.asarray(tables.f).reshape(1, last.num_states, last.num_actions)
    next_cells = np.full(f.shape, -1)
    rewards, bootstrap = np.zeros(f.shape), np.zeros(f.shape)
    for t in rosbags_messages(bag, "/mtaps/transition"):
        if t.episode < switch:
            next_cells[0, t.state, t.action], rewards[0, t.state, t.action] = t.next_state, t.reward
            bootstrap[0, t.state, t.action] = 0.0 if t.done else config.shared.gamma
    weight = experienced_weight(f, experienced_values(next_cells, rewards, bootstrap))[0]
    assert weight > 0 and teachers["biased_right"]["w_n"] == pytest.approx(weight)
    assert teachers["biased_left"]["w_n"] is None                # never left, never merged


def test_cli_writes_json_csv_and_plot(recorded, tmp_path):
    record_dir, _, _ = recorded
    out = tmp_path / "score"
    done = mtaps("score", record_dir / "naive", record_dir / "single" / "trial_001", "--out", out)
    scores = json.loads((out / "score.json").read_text())
    assert [s["bag"] for s in scores["bags"]] == [str(record_dir / "naive" / f"trial_{k:03d}") for k in range(4)] + [
        str(record_dir / "single" / "trial_001")]
    assert scores == score_bags([record_dir / "naive", record_dir / "single" / "trial_001"])
    rows = (out / "episodes.csv").read_text().splitlines()
    assert rows[0] == "bag,episode,reward,cumulative_reward,q_difference"
    assert len(rows) == 1 + sum(s["episodes"] for s in scores["bags"])
    assert (out / "teachers.csv").read_text().count("\n") == 1 + sum(len(s["teachers"]) for s in scores["bags"])
    assert (out / "score.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "trial_000" in done.stdout


def test_bad_inputs_get_a_message_naming_the_file(tmp_path):
    not_a_bag = tmp_path / "notes.mcap"
    not_a_bag.write_text("not an mcap file")
    no_env_info = tmp_path / "no_env_info"
    with BagWriter(no_env_info) as bag:
        bag.add_topic("/mtaps/transition", "mtaps_interfaces/msg/Transition")
        bag.write_message("/mtaps/transition", {"episode": 0, "reward": -0.5}, 1_000_000_000)
    garbled = tmp_path / "garbled"
    garbled.mkdir()
    (garbled / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n  files: :\n")
    for path, problem in ((not_a_bag, "not an MCAP file"), (no_env_info, "no EnvInfo"),
                          (tmp_path / "missing", "no such bag"), (tmp_path / ("x" * 300), "File name too long"),
                          (garbled, "metadata.yaml: not YAML (did not find expected ',' or ']' at line 2")):
        done = mtaps("score", path, "--out", tmp_path / "out", check=False)
        assert done.returncode == 2
        assert str(path) in done.stderr and problem in done.stderr
        assert "Traceback" not in done.stderr and "Mark object" not in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
        with pytest.raises(BagError, match=re.escape(problem)):
            score_bags([path])


def test_a_truncated_bag_is_scored_up_to_the_cut(recorded, tmp_path):
    record_dir, _, results = recorded
    whole = record_dir / "dm_taps" / "trial_002"
    mcap = tmp_path / "cut.mcap"
    data = (whole / "trial_002_0.mcap").read_bytes()
    mcap.write_bytes(data[:len(data) * 6 // 10])
    score = score_bags([mcap])["bags"][0]
    assert score["truncated"] and "scored up to the cut" in score["cut"]
    episodes = score["episodes"]
    assert 0 < episodes < results["dm_taps"].rewards.shape[1]
    complete = results["dm_taps"].rewards[2, :episodes - 1].tolist()
    assert score["episode_reward"][:episodes - 1] == complete
    done = mtaps("score", mcap, "--out", tmp_path / "out")
    assert "truncated" in done.stderr and json.loads((tmp_path / "out" / "score.json").read_text())["bags"][0]["truncated"]


def copy_with_messages_after(source_dir, bag_path, extra):
    """A copy of the bag at `source_dir`, with `extra` ([(topic, fields)]) written 1 ns apart after its last
    message: a recorded session plus the messages a test wants scored beside it."""
    source = BagReader(source_dir)
    with BagWriter(bag_path) as bag:
        for topic, record in source.topics().items():
            bag.add_topic(topic, record.type_name)
        for message in source.messages(raw=True):
            bag.write(message.topic, message.message, message.log_time_ns)
        for offset, (topic, fields) in enumerate(extra, start=1):
            bag.write_message(topic, fields, message.log_time_ns + offset)
    return bag_path


def test_messages_that_do_not_fit_the_grid_are_left_out_and_counted(recorded, tmp_path):
    record_dir, _, _ = recorded
    bag_path = copy_with_messages_after(record_dir / "naive" / "trial_000", tmp_path / "odd", [
        ("/mtaps/transition", {"episode": 0, "state": 999, "reward": 100.0}),
        ("/mtaps/feedback", {"teacher_id": "biased_right", "action": 9, "value": 1}),
        ("/mtaps/transition", {"episode": 4_000_000_000, "reward": -0.5})])
    odd, whole = (score_bags([path])["bags"][0] for path in (bag_path, record_dir / "naive" / "trial_000"))
    assert odd["malformed"] == {"/mtaps/transition": 2, "/mtaps/feedback": 1} and whole["malformed"] == {}
    assert odd["episode_reward"] == whole["episode_reward"] and odd["teachers"] == whole["teachers"]
    done = mtaps("score", bag_path, "--out", tmp_path / "out")
    assert "left out 2 /mtaps/transition messages" in done.stderr


def test_a_step_asked_again_scores_once(tmp_path):
    """A learner with no reply asks for its step again; the env repeats the Transition and the teachers their
    answer. The bag then holds the step twice, the learner learned it once, and so does the score."""
    from conftest import ROOT
    from mtaps_ros.bag.score import score_session
    from mtaps_ros.bag.session import SCORED_TOPICS, session_from_messages

    messages = [(m.topic, m.message) for m in BagReader(ROOT / "bags" / "sample").messages(SCORED_TOPICS)]
    asked = next(i for i, (topic, m) in enumerate(messages) if topic == "/mtaps/transition" and m.episode == 3)
    step = messages[asked][1]
    answers = [(topic, m) for topic, m in messages if topic == "/mtaps/feedback"
               and (m.episode, m.step) == (step.episode, step.step)]
    assert answers
    repeated = messages[:asked + 1] + [messages[asked]] + answers + messages[asked + 1:]
    once, twice = (score_session(session_from_messages("sample", msgs)) for msgs in (messages, repeated))
    assert once == twice


def test_a_transition_with_a_non_finite_reward_is_left_out_and_counted(recorded, tmp_path):
    """Issue 7: one Transition with a NaN reward in a bag made `mtaps score` report total reward NaN."""
    record_dir, _, _ = recorded
    bag_path = copy_with_messages_after(record_dir / "naive" / "trial_000", tmp_path / "nan", [
        ("/mtaps/transition", {"episode": 0, "step": 99, "reward": reward})
        for reward in (float("nan"), float("inf"), -float("inf"))])
    bad, whole = (score_bags([path])["bags"][0] for path in (bag_path, record_dir / "naive" / "trial_000"))
    assert bad["malformed"] == {"/mtaps/transition": 3} and whole["malformed"] == {}
    assert bad["total_reward"] == whole["total_reward"] and bad["episode_reward"] == whole["episode_reward"]
