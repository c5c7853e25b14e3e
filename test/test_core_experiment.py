"""The headless runner: the CLI's three files, determinism, batch-of-one == batch row, the observer
calls, and the paper's claim 2 on a reduced seeded run."""
import argparse
import csv
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from mtaps_ros.cli import experiment as experiment_cli
from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import run_condition
from mtaps_ros.core.metrics import switch_dip

EXPERIMENTS = config_dir() / "experiments"
SMOKE = EXPERIMENTS / "smoke.yaml"
SUMMARY_KEYS = {"final_q_diff_mean", "final_q_diff_std", "cumulative_reward_mean", "cumulative_reward_std",
                "switch_dip_mean"}


def run_cli(*argv):
    parser = argparse.ArgumentParser()
    experiment_cli.configure(parser)
    return experiment_cli.run(parser.parse_args([str(a) for a in argv]))


def test_experiment_command_writes_summary_curves_and_figure(tmp_path):
    out = tmp_path / "out"
    completed = subprocess.run([str(Path(sys.prefix) / "bin" / "mtaps"), "experiment", str(SMOKE), "--out", str(out),
                                "--trials", "3", "--episodes", "8", "--seed", "5"], capture_output=True, text=True,
                               timeout=120)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["conditions"]) == {"naive", "single", "dm_taps"}
    for stats in summary["conditions"].values():
        assert SUMMARY_KEYS <= set(stats) and all(np.isfinite(stats[key]) for key in SUMMARY_KEYS)
    assert summary["config"]["trials"] == 3 and summary["config"]["episodes"] == 8 and summary["config"]["seed"] == 5
    rows = list(csv.DictReader((out / "curves.csv").open()))
    assert len(rows) == 3 * 8
    assert set(rows[0]) == {"condition", "episode", "reward_mean", "reward_std", "q_diff_mean", "q_diff_std"}
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "summary.json" in completed.stdout


def test_same_seed_same_results_other_seed_other_results_any_jobs(tmp_path):
    for name, seed, jobs in (("a", 1, 1), ("b", 1, 2), ("c", 2, 1)):
        assert run_cli(SMOKE, "--out", tmp_path / name, "--seed", seed, "--jobs", jobs, "--quiet") == 0
    read = {name: json.loads((tmp_path / name / "summary.json").read_text())["conditions"] for name in "abc"}
    assert read["a"] == read["b"]
    assert read["a"] != read["c"]
    assert (tmp_path / "a" / "curves.csv").read_text() == (tmp_path / "b" / "curves.csv").read_text()


@pytest.mark.parametrize("argv, message", [
    (["--trials", "0"], "--trials must be at least 1"),
    (["--conditions", "best"], "no condition ['best']"),
])
def test_bad_arguments_exit_2_with_a_clear_message(tmp_path, capsys, argv, message):
    assert run_cli(SMOKE, "--out", tmp_path, *argv) == 2
    assert message in capsys.readouterr().err


def test_bad_config_exits_2_naming_the_file_and_key(tmp_path, capsys):
    document = yaml.safe_load(SMOKE.read_text())
    document["learner_node"]["ros__parameters"]["theta"] = -1
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document))
    assert run_cli(path, "--out", tmp_path / "out") == 2
    assert f"{path}: learner_node.theta: out of range" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


class Recorder:
    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args: self.calls.append((name, *args))


def test_a_batch_of_one_equals_its_row_of_the_batch():
    config = load_config(SMOKE)
    for name in config.conditions:
        batch_recorder, alone_recorder = Recorder(), Recorder()
        batch = run_condition(config, name, trial_ids=range(5), episodes=10, seed=3, observer=batch_recorder)
        alone = run_condition(config, name, trial_ids=[2], episodes=10, seed=3, observer=alone_recorder)
        for field in ("rewards", "q_diff", "steps"):
            np.testing.assert_array_equal(getattr(alone, field)[0], getattr(batch, field)[2])
        trial_two = [call for call in batch_recorder.calls if call[1] == 2]
        assert [repr(c) for c in trial_two] == [repr(c) for c in alone_recorder.calls]


def test_observer_sees_every_step_feedback_and_teacher_event():
    config = load_config(SMOKE)
    recorder = Recorder()
    result = run_condition(config, "dm_taps", trial_ids=[0, 1], episodes=10, seed=0, observer=recorder)
    kinds = [call[0] for call in recorder.calls]
    assert kinds.count("env_info") == 2 and kinds.count("learner_status") == 2 * 10
    transitions = [call for call in recorder.calls if call[0] == "transition"]
    assert len(transitions) == result.steps.sum() == kinds.count("action")
    assert kinds.count("feedback") == len(transitions)  # one present teacher at a time
    assert {call[7] for call in recorder.calls if call[0] == "feedback"} == {-1, 0, 1}  # ABSTAIN included
    events = [call[1:] for call in recorder.calls if call[0] == "teacher_event" and call[1] == 0]
    assert [(tid, kind, episode) for _, tid, kind, episode, *_ in events] == [
        ("biased_right", "arrive", 0), ("biased_right", "leave", 5), ("biased_left", "arrive", 5)]
    assert yaml.safe_load(events[0][5])["prefer"] == "right"
    ends = [call for call in transitions if call[1] == 0 and call[2] == 0][-1]
    assert ends[8] or ends[9]  # the episode's last transition is done or truncated


def test_switch_dip_is_the_mean_before_minus_the_mean_after():
    rewards = np.array([[-1.0, -1.0, -3.0, -2.0], [-2.0, -1.0, -1.0, -1.0]])
    np.testing.assert_allclose(switch_dip(rewards, 2, 2), [-1.0 - -2.5, -1.5 - -1.0])
    np.testing.assert_allclose(switch_dip(rewards, 2, 1), [-1.0 - -3.0, -1.0 - -1.0])


def test_claim_2_dm_taps_ends_closer_to_the_true_q_than_the_perfect_oracle_at_low_theta():
    config = load_config(EXPERIMENTS / "fig2a.yaml")
    trials = 20
    final = {name: run_condition(config, name, trial_ids=range(trials), seed=1).q_diff[:, -1]
             for name in ("single", "dm_taps")}
    gap = final["single"].mean() - final["dm_taps"].mean()
    standard_error = np.sqrt(final["single"].var() / trials + final["dm_taps"].var() / trials)
    assert gap > standard_error, (gap, standard_error)


def test_episodes_other_than_the_config_scale_the_teacher_schedule():
    config = load_config(EXPERIMENTS / "fig2a.yaml")
    recorder = Recorder()
    run_condition(replace(config), "dm_taps", trial_ids=[0], episodes=10, observer=recorder)
    joins = [(call[2], call[4]) for call in recorder.calls if call[0] == "teacher_event" and call[3] == "arrive"]
    assert joins == [("biased_right", 0), ("biased_left", 5)]
