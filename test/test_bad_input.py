"""Bad input to any node is one line naming what is wrong and exit code 2, never a traceback: a params file
that is missing or not YAML, a key that the node does not have (in its own section, a wildcard section, or
-p), an over-long path. Text from messages reaches the session summary cleaned and shortened."""
import subprocess

import pytest

from conftest import EXE_DIR
from mtaps_ros.cli.session import SessionLog

NODES = ["env_node", "learner_node", "oracle_teacher", "recorder", "human_teacher"]


def run(ros_env, *cmd):
    return subprocess.run([str(c) for c in cmd], env=ros_env, capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)


def assert_one_line(done, *named):
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 600, done.stderr[:2000]
    for text in named:
        assert text in lines[0]


@pytest.mark.parametrize("node", NODES)
def test_a_missing_params_file(tmp_path, ros_env, node):
    missing = tmp_path / "no_such.yaml"
    assert_one_line(run(ros_env, EXE_DIR / node, "--ros-args", "--params-file", missing), str(missing),
                    "cannot read the parameters file")


@pytest.mark.parametrize("node", NODES[:2])
def test_a_params_file_that_is_not_yaml(tmp_path, ros_env, node):
    broken = tmp_path / "broken.yaml"
    broken.write_text("env_node: [\n")
    assert_one_line(run(ros_env, EXE_DIR / node, "--ros-args", "--params-file", broken), str(broken), "YAML")


@pytest.mark.parametrize("node, section", [("env_node", "env_node"), ("learner_node", "learner_node"),
                                           ("oracle_teacher", "oracle_teacher"), ("recorder", "recorder"),
                                           ("env_node", "/**")])
def test_an_unknown_key_in_a_node_section(tmp_path, ros_env, node, section):
    config = tmp_path / "unknown.yaml"
    config.write_text(f"'{section}':\n  ros__parameters: {{colour: red}}\n")
    assert_one_line(run(ros_env, EXE_DIR / node, "--ros-args", "--params-file", config), str(config),
                    "unknown key 'colour'", "known keys:")


def test_an_unknown_key_on_the_command_line(ros_env):
    assert_one_line(run(ros_env, EXE_DIR / "learner_node", "--ros-args", "-p", "thetaa:=0.1"), "unknown key 'thetaa'")


def test_a_key_of_another_node_in_a_node_section(tmp_path, ros_env):
    config = tmp_path / "misplaced.yaml"
    config.write_text("learner_node:\n  ros__parameters: {episodes: 10}\n")
    assert_one_line(run(ros_env, EXE_DIR / "learner_node", "--ros-args", "--params-file", config),
                    "unknown key 'episodes'")


@pytest.mark.parametrize("args", [["--params-file", "/tmp/" + "/".join(["p" * 200] * 30) + ".yaml"],
                                  ["-p", "map:=/tmp/" + "/".join(["m" * 200] * 30) + ".yaml"]])
def test_an_over_long_path_is_one_short_line(ros_env, args):
    assert_one_line(run(ros_env, EXE_DIR / "env_node", "--ros-args", *args), "characters)", "too long")


def test_the_summary_cleans_and_shortens_ids_from_messages():
    log = SessionLog(episodes=1)
    hostile = "\x1b[2J\x1b]0;owned\x07" + "x" * 100_000
    log.add_transition({"episode": 0, "step": 0, "reward": -0.5, "done": True, "truncated": False,
                        "feedback_from": [hostile]}, 1.0)
    log.events.append({"teacher_id": hostile, "kind": "ARRIVE", "episode": 0, "leave_episode": 0})
    log.feedback.append({"teacher_id": hostile, "episode": 0, "step": 0, "state": 0, "action": 0, "value": 1})
    summary = log.summary(1.0)
    assert "\x1b" not in summary and "\x07" not in summary
    assert max(map(len, summary.splitlines())) < 120
    assert summary.count("(100014 characters)") == 3


@pytest.mark.parametrize("node", NODES)
def test_help_names_the_types_in_words(ros_env, node):
    done = run(ros_env, EXE_DIR / node, "--help")
    assert done.returncode == 0
    assert " a integer" not in done.stdout and "_array" not in done.stdout
