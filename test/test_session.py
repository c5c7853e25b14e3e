"""`mtaps session` over real DDS: two biased oracles switching mid-session, the same learning curve as the
headless runner, and a learner that restarts from the tables it saved."""
import json
import subprocess
from dataclasses import replace

import numpy as np
from mcap.reader import make_reader

from conftest import VENV
from mtaps_ros.core.config import Condition, load_config
from mtaps_ros.core.experiment import run_condition

EPISODES, SWITCH = 6, 3
CONFIG = f"""
/**:
  ros__parameters: {{map: env_a, seed: 3, trial: 2, gamma: 0.9, max_moves: 40}}
env_node:
  ros__parameters: {{mode: lockstep, feedback_timeout: 5.0, episodes: {EPISODES}}}
learner_node:
  ros__parameters: {{algorithm: dm_taps, tau: 0.1, theta: 0.1, update_f: weighted{{tables}}}}
biased_right:
  ros__parameters: {{model: biased, prefer: right, likelihood: 0.9, join_episode: 0, leave_episode: {SWITCH}}}
biased_left:
  ros__parameters: {{model: biased, prefer: left, likelihood: 0.9, join_episode: {SWITCH}, leave_episode: -1}}
mtaps:
  ros__parameters: {{episodes: {EPISODES}, teachers: [biased_right, biased_left]}}
"""


def write_config(tmp_path, tables_file=None, learner=""):
    """CONFIG as session.yaml; `learner` is more of the learner_node section (", key: value, ...")."""
    path = tmp_path / "session.yaml"
    path.write_text(CONFIG.replace("{tables}", (f", tables_file: {tables_file}" if tables_file else "") + learner))
    return path


def run_session(config, ros_env, out, *extra):
    done = subprocess.run([VENV / "bin" / "mtaps", "session", config, "--json", out, "--timeout", "90", *extra],
                          env=ros_env, capture_output=True, text=True, timeout=150)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(out.read_text()), done.stdout


def episode_end_statuses(log):
    """The learner's status at the end of each episode: the first one stamped after its last transition."""
    last_stamp = {}
    for row in log["transitions"]:
        last_stamp[row["episode"]] = row["stamp"]
    return [next(s for s in log["statuses"] if s["stamp"] >= last_stamp[e]) for e in sorted(last_stamp)]


def test_switching_oracles_arrive_leave_and_merge(tmp_path, ros_env):
    bag = tmp_path / "bags" / "switch"
    log, summary = run_session(write_config(tmp_path), ros_env, tmp_path / "log.json", "--record", bag)
    assert len(log["rewards"]) == EPISODES
    kinds = [(e["teacher_id"], e["kind"], e["episode"]) for e in log["events"]]
    assert ("biased_right", "ARRIVE", 0) in kinds and ("biased_left", "ARRIVE", SWITCH) in kinds
    assert ("biased_right", "LEAVE", SWITCH) in kinds
    for row in log["transitions"]:
        assert row["feedback_from"] == (["biased_right"] if row["episode"] < SWITCH else ["biased_left"])
    ends = episode_end_statuses(log)
    assert [[t["teacher_id"] for t in s["teachers"]] for s in ends] == \
        [["biased_right"]] * SWITCH + [["biased_left"]] * (EPISODES - SWITCH)
    # biased_right's F was merged into the global F when it left: weighted by w_n (Alg. 3).
    before, after = ends[SWITCH - 1], ends[SWITCH]
    assert after["merged_teacher_ids"] == ["biased_right"]
    weight = after["merged_weights"][0]
    f_right = np.array(before["teachers"][0]["f"])
    assert np.abs(f_right).sum() > 0
    np.testing.assert_array_equal(after["global_f"], max(weight, 0.0) * f_right)
    assert "biased_right" in summary and "biased_left" in summary
    # --record started the recorder before the steps: the bag holds every transition the session saw.
    with open(bag / "switch_0.mcap", "rb") as handle:
        recorded = sum(1 for _ in make_reader(handle).iter_messages(topics=["/mtaps/transition"]))
    assert recorded == len(log["transitions"])


def test_lockstep_session_equals_headless_runner(tmp_path, ros_env):
    config_path = write_config(tmp_path)
    log, _ = run_session(config_path, ros_env, tmp_path / "log.json")

    config = load_config(config_path)
    condition = Condition("session", config.learner, config.session_teachers)
    runner = RunnerLog()
    result = run_condition(replace(config, conditions={"session": condition}), "session",
                           trial_ids=(config.shared.trial,), observer=runner)

    live_steps = [(r["episode"], r["step"], r["state"], r["action"], r["reward"], r["next_state"], r["done"],
                   r["truncated"], r["feedback_from"]) for r in log["transitions"]]
    assert live_steps == runner.steps
    live_feedback = sorted((f["teacher_id"], f["episode"], f["step"], f["value"]) for f in log["feedback"]
                           if f["episode"] < EPISODES)
    assert live_feedback == sorted(runner.feedback_values)
    assert log["rewards"] == result.rewards[0].tolist()
    keys = ("global_q", "global_f", "teachers", "merged_teacher_ids", "merged_weights")
    live_tables = [{k: s[k] for k in keys} for s in episode_end_statuses(log)]
    assert live_tables == [{k: s[k] for k in keys} for s in runner.statuses]


class RunnerLog:
    """The headless runner's observer (docs/DESIGN.md), keeping what the live session is compared with."""

    def __init__(self):
        self.steps, self.feedback_values, self.statuses = [], [], []

    def transition(self, trial, episode, step, state, action, reward, next_state, done, truncated, feedback_from):
        self.steps.append((episode, step, state, action, reward, next_state, done, truncated, feedback_from))

    def feedback(self, trial, teacher_id, episode, step, state, action, value):
        self.feedback_values.append((teacher_id, episode, step, value))

    def learner_status(self, trial, episode, status):
        self.statuses.append(status)

    def env_info(self, *args):
        pass

    def teacher_event(self, *args):
        pass

    def action(self, *args):
        pass


def test_learner_restarts_from_saved_tables(tmp_path, ros_env):
    tables = tmp_path / "tables.npz"
    config = write_config(tmp_path, tables_file=tables)
    first, _ = run_session(config, ros_env, tmp_path / "first.json")
    saved = np.load(tables)
    assert saved["global_q"].any() and saved["global_f"].any()
    assert first["statuses"][0]["global_q"] == [0.0] * len(first["statuses"][0]["global_q"])
    second, _ = run_session(config, ros_env, tmp_path / "second.json")
    # The restarted learner's first status, before its first step, holds exactly the saved tables.
    assert second["statuses"][0]["global_q"] == saved["global_q"][0].ravel().tolist()
    assert second["statuses"][0]["global_f"] == saved["global_f"][0].ravel().tolist()


RESOLVED = """
import json, sys
import rclpy
from rclpy.node import Node
rclpy.init(args=sys.argv)
node = Node(sys.argv[1], automatically_declare_parameters_from_overrides=True)
print(json.dumps({name: node.get_parameter(name).value for name in ("wait_for_teachers", "wait_for_subscribers",
                                                                    "episodes") if node.has_parameter(name)}))
"""


def test_the_sessions_own_values_win_over_the_same_keys_in_the_config(tmp_path, ros_env):
    """rcl lets a params file's node section win over a plain `-p NAME:=VALUE`: the session names the node in
    its own values, so that its waits and its episodes are what the nodes resolve (a config's
    wait_for_subscribers once replaced them, and the learner started without the session's observer)."""
    from mtaps_ros.cli.session import node_commands
    path = write_config(tmp_path, learner=", wait_for_subscribers: 1, wait_for_teachers: [nobody]")
    path.write_text(path.read_text().replace(f"feedback_timeout: 5.0, episodes: {EPISODES}",
                                             "feedback_timeout: 5.0, episodes: 999"))
    assert "episodes: 999" in path.read_text()
    commands = dict(node_commands(path, load_config(path)))
    resolved = {}
    for node in ("learner_node", "env_node"):
        done = subprocess.run([VENV / "bin" / "python", "-c", RESOLVED, node, *map(str, commands[node][1:])],
                              env=ros_env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        resolved[node] = json.loads(done.stdout.strip().splitlines()[-1])
    assert resolved["learner_node"] == {"wait_for_teachers": ["biased_right", "biased_left"],
                                        "wait_for_subscribers": 2}      # the config's 1, and the observer
    assert resolved["env_node"] == {"episodes": EPISODES}
